"""Read blocks from a Pixy2 on a UART or USB-serial port (from a checkout: pip install ".[serial]").

    python examples/pixy2_serial.py /dev/serial0          # Raspberry Pi UART (GPIO 14/15)
    python examples/pixy2_serial.py /dev/ttyACM0 115200   # USB-serial adapter at another baud rate

Try it without a camera: ``pyxy emulate --source IMAGE --pty`` prints a
pseudo-terminal's path; give that path here. Without a Pixy the script ends
with one sentence saying what it tried and what to check, not a traceback.
"""

from __future__ import annotations

import sys
from importlib import resources

from pyxy.devices import Pixy2
from pyxy.errors import PyxyError


def main() -> int:
    port = sys.argv[1] if len(sys.argv) > 1 else "/dev/serial0"
    baudrate = int(sys.argv[2]) if len(sys.argv) > 2 else 19200
    try:
        with Pixy2.open_serial(port, baudrate, timeout=1.0) as pixy:
            version = pixy.get_version()
            print(
                f"Pixy2 hardware 0x{version.hardware:04x}, firmware {version.firmware_major}.{version.firmware_minor}"
            )
            print("frame size", pixy.get_resolution(), "at", pixy.get_fps(), "fps")
            for _ in range(100):
                blocks = pixy.get_blocks()
                print([(b.signature, b.x, b.y, b.width, b.height, b.index, b.age) for b in blocks])
    except (OSError, PyxyError) as exc:
        image = resources.files("pyxy") / "data" / "astronaut.png"
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(
            f"Could not read blocks from a Pixy2 on {port} at {baudrate} baud ({reason}); check the cable, the port "
            "name and PixyMon's 'Data out port' (UART), or try it without a camera: run "
            f"'pyxy emulate --source {image} --pty' and give this script the path it prints.",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
