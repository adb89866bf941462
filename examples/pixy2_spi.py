"""Read blocks from a Pixy2 on SPI (from a checkout: pip install ".[spi]"; enable SPI with raspi-config).

    python examples/pixy2_spi.py          # /dev/spidev0.0
    python examples/pixy2_spi.py 0 1      # /dev/spidev0.1

Set PixyMon's "Data out port" to "SPI with SS". Without a Pixy the script
ends with one sentence saying what it tried and what to check, not a
traceback; the emulator (``pyxy emulate --pty``) serves the same Pixy2
requests on a serial line, which ``examples/pixy2_serial.py`` reads.
"""

from __future__ import annotations

import sys
from importlib import resources

from pyxy.devices import Pixy2
from pyxy.errors import MissingExtraError, PyxyError


def main() -> int:
    bus = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    device = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    try:
        with Pixy2.open_spi(bus, device, timeout=1.0) as pixy:
            print(pixy.get_version())
            pixy.set_lamp(True, False)
            try:
                for _ in range(100):
                    print([(b.signature, b.x, b.y, b.index) for b in pixy.get_blocks(sigmap=0x01)])
            finally:
                pixy.set_lamp(False, False)
    except (OSError, PyxyError) as exc:
        image = resources.files("pyxy") / "data" / "astronaut.png"
        if isinstance(exc, MissingExtraError):
            check = 'install the SPI package from the checkout with pip install ".[spi]"'
        else:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            check = f"({reason}); check the wiring, that SPI is enabled and PixyMon's 'Data out port' (SPI with SS)"
        print(
            f"Could not read blocks from a Pixy2 on /dev/spidev{bus}.{device}: {check}; or try the same client "
            f"without a camera: run 'pyxy emulate --source {image} --pty' and "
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
