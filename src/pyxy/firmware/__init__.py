"""Firmware-exact mode: what a real Pixy (CMUcam5) on firmware 2.0.19 reports, quirks included.

pyxy's own pipeline (:class:`pyxy.Pipeline`) follows the paper. This
subpackage follows the camera instead, bit for bit, so that signatures
move between pyxy and a real Pixy (PixyMon ``.prm`` files) and a laptop can
predict what the camera will send. Each stage is exposed on its own::

    FirmwareSignature x 7, Params            taught (u, v) boxes; firmware parameters
        --build_lut-->  uint8[4096]          stage 2: the M0 core's 64x64 (u, v) table
    raw 320x200 Bayer --teach_region / teach_point--> FirmwareSignature   (stage 3)
    bayer 640x400 --qvals(bayer, lut)--> Qvals                             (stage 4, M0)
    Qvals --blobify(qvals, signatures, params)--> FirmwareBlocks           (stage 5, M4)
          (its steps on their own: segments(...), assembled_blobs(...), then
           blobify_assembled(blobs, signatures, params): the block rules and colour codes;
           the HS pipeline's rules="pixy" runs the same block-rules kernel, pyxy.rules)
    Pipeline(signatures, params).process_bayer(bayer) = stages 4 + 5
    Pipeline.process(image, channels=...) = mosaic (640x400 Bayer), then process_bayer
    FirmwareBlocks --pyxy.protocol.pixy1.encode_frame--> the bytes Pixy sends

    read_prm(path) / write_prm(path, signatures, params, labels)   PixyMon parameter files
    to_hs_signature / from_hs_signature      approximate conversions to and from pyxy.Signature

The facts (constants, formulas, quirks) are in ``../shared/spec/pixy1-firmware.md``;
the README's "Firmware-exact mode" section lists where that text left a
choice and what pyxy chose.
"""

from pyxy.firmware.blobs import (
    ASSEMBLED_DTYPE,
    CC_BLOCK_DTYPE,
    NORMAL_BLOCK_DTYPE,
    SEGMENT_DTYPE,
    FirmwareBlocks,
    assembled_blobs,
    blobify,
    blobify_assembled,
    segments,
)
from pyxy.firmware.convert import firmware_accepts, from_hs_signature, hs_accepts, to_hs_signature
from pyxy.firmware.lut import LUT_SIZE, build_lut, lut_index
from pyxy.firmware.pipeline import Pipeline, mosaic, teach_frame
from pyxy.firmware.prm import PrmEntry, PrmFile, read_prm, write_prm
from pyxy.firmware.qvals import QVAL_DTYPE, QVAL_FRAME_END, QVAL_LINE_BEGIN, QVAL_OVERRUN, make_qvals, qvals
from pyxy.firmware.signature import (
    FIRMWARE_VERSION,
    ColorCodeMode,
    FirmwareSignature,
    Params,
    runtime_boxes,
)
from pyxy.firmware.teach import grow_region, teach_point, teach_region

__all__ = [
    "ASSEMBLED_DTYPE",
    "CC_BLOCK_DTYPE",
    "FIRMWARE_VERSION",
    "LUT_SIZE",
    "NORMAL_BLOCK_DTYPE",
    "QVAL_DTYPE",
    "QVAL_FRAME_END",
    "QVAL_LINE_BEGIN",
    "QVAL_OVERRUN",
    "SEGMENT_DTYPE",
    "ColorCodeMode",
    "FirmwareBlocks",
    "FirmwareSignature",
    "Params",
    "Pipeline",
    "PrmEntry",
    "PrmFile",
    "assembled_blobs",
    "blobify",
    "blobify_assembled",
    "build_lut",
    "firmware_accepts",
    "from_hs_signature",
    "grow_region",
    "hs_accepts",
    "lut_index",
    "make_qvals",
    "mosaic",
    "qvals",
    "read_prm",
    "runtime_boxes",
    "segments",
    "teach_frame",
    "teach_point",
    "teach_region",
    "to_hs_signature",
    "write_prm",
]
