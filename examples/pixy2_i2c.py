"""Read blocks from a Pixy2 on I2C (from a checkout: pip install ".[i2c]"; enable I2C with raspi-config).

    python examples/pixy2_i2c.py          # /dev/i2c-1, address 0x54
    python examples/pixy2_i2c.py 1 0x55

Set PixyMon's "Data out port" to "I2C". Without a Pixy the script ends with
one sentence saying what it tried and what to check, not a traceback; the
emulator (``pyxy emulate --pty``) serves the same Pixy2 requests on a serial
line, which ``examples/pixy2_serial.py`` reads.
"""

from __future__ import annotations

import sys
from importlib import resources

from pyxy.devices import Pixy2
from pyxy.errors import MissingExtraError, PyxyError


def main() -> int:
    bus = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    address = int(sys.argv[2], 0) if len(sys.argv) > 2 else 0x54
    try:
        with Pixy2.open_i2c(bus, address, timeout=1.0) as pixy:
            print(pixy.get_version())
            for _ in range(100):
                blocks = pixy.get_blocks(max_blocks=4)
                if blocks:
                    pan = 1000 * blocks[0].x // 316  # point the pan servo at the largest block
                    pixy.set_servos(pan, 500)
                print([(b.signature, b.x, b.y) for b in blocks])
    except (OSError, PyxyError) as exc:
        image = resources.files("pyxy") / "data" / "astronaut.png"
        if isinstance(exc, MissingExtraError):
            check = 'install the I2C package from the checkout with pip install ".[i2c]"'
        else:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            check = (
                f"({reason}); check the wiring, that I2C is enabled (i2cdetect -y {bus} should show "
                f"{address:x}) and PixyMon's 'Data out port' (I2C)"
            )
        print(
            f"Could not read blocks from a Pixy2 at I2C address 0x{address:x} on /dev/i2c-{bus}: {check}; or try "
            f"the same client without a camera: run 'pyxy emulate --source {image} --pty' and "
            "'python examples/pixy2_serial.py' with the path it prints (the emulator speaks the Pixy2 protocol on "
            "a serial line).",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
