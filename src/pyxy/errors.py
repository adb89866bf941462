"""The exceptions pyxy raises.

Every error pyxy raises on purpose is a :class:`PyxyError`, and also the
builtin exception that fits, so callers can catch either::

    try:
        pipeline.process(frame)
    except ValueError:       # or pyxy.PyxyError, or pyxy.FrameError
        ...

Messages name the argument, what was expected and what came.
"""

from __future__ import annotations

__all__ = [
    "DeviceError",
    "DeviceNotFound",
    "DeviceOpenError",
    "DevicePermissionError",
    "DeviceTimeout",
    "FirmwareError",
    "FrameError",
    "FrameTypeError",
    "MissingExtraError",
    "ParameterError",
    "ParameterTypeError",
    "PrmError",
    "ProtocolError",
    "PyxyError",
    "SignatureError",
    "SourceError",
    "TeachError",
    "TeachWarning",
]


class PyxyError(Exception):
    """Root of every error pyxy raises on purpose."""


class FrameError(PyxyError, ValueError):
    """A frame has the wrong shape or layout (for example not H x W x 3)."""


class FrameTypeError(FrameError, TypeError):
    """A frame is not a numpy array of ``uint8``."""


class SignatureError(PyxyError, ValueError):
    """A signature, a signature set or a signature file is invalid."""


class ParameterError(PyxyError, ValueError):
    """An option (``min_run``, ``channels``, ...) is out of range or of the wrong kind."""


class ParameterTypeError(ParameterError, TypeError):
    """An option has the wrong type (``min_run="2"``, ``min_run=True``)."""


class ProtocolError(PyxyError, ValueError):
    """A wire codec was used wrongly: a field that does not fit its wire format, data fed after ``close()``.

    Decoders never raise this for what a peer sent: garbage on the line is
    counted in the decoder's ``stats`` and skipped.
    """


class TeachError(PyxyError, ValueError):
    """A sample cannot make a usable signature (grey, too small, outside the image, ...)."""


class SourceError(PyxyError, OSError):
    """An image, a video or a camera cannot be read (:mod:`pyxy.images`)."""


class TeachWarning(UserWarning):
    """A teach went ahead with something the user may not have meant (a region clipped to the image)."""


class FirmwareError(PyxyError, ValueError):
    """Input the firmware-exact pipeline (``pyxy.firmware``) cannot take.

    For example a hand-built Qval stream the Pixy's M0 core could never send
    (a signature bit of 0, a column outside 1..319, no end-of-frame marker),
    which the real M4 code would crash on or read out of bounds with.
    """


class PrmError(SignatureError):
    """A PixyMon ``.prm`` parameter file is malformed.

    ``key`` is the parameter at fault (``"signature3"``, ``"Min brightness"``),
    or ``None`` when the file as a whole is wrong (not XML, wrong root).
    """

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


class DeviceTimeout(PyxyError, TimeoutError):
    """A device (a real Pixy, an emulator) did not answer within the timeout."""


class DeviceError(PyxyError, RuntimeError):
    """A device answered with an error.

    ``code`` is the device's error code (a ``pyxy.protocol.pixy2.ErrorCode``
    when it is a known one, such as ``SER_ERROR_BUTTON_OVERRIDE``), a negative
    result of a setter, or ``None`` when the reply itself was bad (its
    checksum failed again after a retry).
    """

    def __init__(self, message: str, code: int | None = None) -> None:
        super().__init__(message)
        self.code = code


class MissingExtraError(PyxyError, ImportError):
    """An optional part of pyxy needs a package that is not installed.

    ``extra`` names the pyxy extra that installs it; from a checkout of pyxy
    that is ``pip install ".[serial]"`` (``"pyxy[serial]"`` would look for
    pyxy on a package index).
    """

    def __init__(self, message: str, extra: str) -> None:
        super().__init__(message)
        self.extra = extra


class DeviceOpenError(DeviceError, OSError):
    """A port or bus could not be opened (a serial port another program holds, a device that went away).

    Also an :class:`OSError`, as the failure is the operating system's;
    ``errno`` is the system's error number when one is known. The message
    names the port and what to check. ``code`` is ``None``.
    """


class DeviceNotFound(DeviceOpenError):
    """No camera was found where one was looked for (no Pixy on USB, none with that serial or bus address,
    no such serial port).

    ``code`` is ``None``.
    """


class DevicePermissionError(DeviceOpenError, PermissionError):
    """The operating system refused access to a camera that is there (a USB device without access rights).

    The message says how to fix it: on Linux, install pyxy's udev rule and
    plug the camera in again.
    """
