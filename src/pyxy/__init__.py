"""pyxy: the Pixy (CMUcam5) colour-tracking camera, reimplemented in Python.

Frames go in, Pixy-style blocks come out::

    import pyxy
    sigs = pyxy.SignatureSet({1: pyxy.Signature(hue=(245, 10), saturation=(120, 255), label="red")})
    for block in pyxy.Pipeline(sigs).process(frame):
        print(block.signature, block.x, block.y, block.width, block.height)

See the README for the pipeline's exact semantics and measured speed.
"""

from pyxy import sample
from pyxy._backend import backend
from pyxy._kernels.blobs import RAW_BLOB_DTYPE
from pyxy.blocks import Block, Blocks
from pyxy.color import class_tables, classify, hsv_full
from pyxy.colorcodes import COLOR_CODE_MODES, octal_code
from pyxy.errors import (
    DeviceError,
    DeviceNotFound,
    DevicePermissionError,
    DeviceTimeout,
    FirmwareError,
    FrameError,
    FrameTypeError,
    MissingExtraError,
    ParameterError,
    ParameterTypeError,
    PrmError,
    ProtocolError,
    PyxyError,
    SignatureError,
    SourceError,
    TeachError,
    TeachWarning,
)
from pyxy.images import Frames, frames, read_image
from pyxy.pipeline import Pipeline
from pyxy.rules import RULES
from pyxy.signatures import MAX_SIGNATURES, Signature, SignatureSet
from pyxy.teach import TeachResult, teach
from pyxy.tracker import Track, Tracker

__version__ = "0.1.0"

__all__ = [
    "COLOR_CODE_MODES",
    "MAX_SIGNATURES",
    "RAW_BLOB_DTYPE",
    "RULES",
    "Block",
    "Blocks",
    "DeviceError",
    "DeviceNotFound",
    "DevicePermissionError",
    "DeviceTimeout",
    "FirmwareError",
    "FrameError",
    "FrameTypeError",
    "Frames",
    "MissingExtraError",
    "ParameterError",
    "ParameterTypeError",
    "Pipeline",
    "PrmError",
    "ProtocolError",
    "PyxyError",
    "Signature",
    "SignatureError",
    "SignatureSet",
    "SourceError",
    "TeachError",
    "TeachResult",
    "TeachWarning",
    "Track",
    "Tracker",
    "__version__",
    "backend",
    "class_tables",
    "classify",
    "frames",
    "hsv_full",
    "octal_code",
    "read_image",
    "sample",
    "teach",
]

_SUBPACKAGES = frozenset({"devices", "firmware", "line", "protocol"})


def __getattr__(name: str) -> object:
    """Import the larger subpackages on first use (devices, firmware, line, protocol)."""
    if name in _SUBPACKAGES:
        import importlib

        return importlib.import_module(f"pyxy.{name}")
    raise AttributeError(f"module 'pyxy' has no attribute {name!r}")
