"""Read frames from a Pixy 1 (CMUcam5) on a UART port (from a checkout: pip install ".[serial]").

    python examples/pixy1_serial.py /dev/serial0

Try it without a camera: ``pyxy emulate --protocol pixy1-uart --source IMAGE --pty``.
Pixy1Reader.open_spi and Pixy1Reader.open_i2c read the SPI and I2C links the same way.
Without a Pixy the script ends with one sentence saying what it tried and what to
check, not a traceback.
"""

from __future__ import annotations

import sys
from importlib import resources

from pyxy.devices import Pixy1Reader
from pyxy.errors import PyxyError


def main() -> int:
    port = sys.argv[1] if len(sys.argv) > 1 else "/dev/serial0"
    frames = 0
    try:
        with Pixy1Reader.open_serial(port, timeout=2.0) as pixy:
            pixy.set_led(0, 32, 0)
            for _, frame in zip(range(100), pixy, strict=False):
                frames += 1
                print([(b.signature, b.x, b.y, b.width, b.height, b.angle) for b in frame.blocks])
            print("checksum errors:", pixy.stats.checksum_errors)
    except (OSError, PyxyError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        problem = f"({reason})"
    except KeyboardInterrupt:
        return 130
    else:
        if frames:
            return 0
        problem = "(no frame arrived)"
    image = resources.files("pyxy") / "data" / "astronaut.png"
    print(
        f"Could not read frames from a Pixy 1 on {port} {problem}; check the cable, the port name and PixyMon's "
        "'Data out port' (UART at 19200 baud), or try it without a camera: run "
        f"'pyxy emulate --protocol pixy1-uart --source {image} --pty' and give this script the path it prints.",
        file=sys.stderr,
    )
    return 1


if __name__ == "__main__":
    sys.exit(main())
