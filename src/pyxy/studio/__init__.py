"""``pyxy studio``: PixyMon in the browser, served from this machine.

A live view of a source's frames with the blocks drawn on them, teaching by
dragging a box, tuning sliders, and signature files, in one page with no
build step and nothing fetched from elsewhere.

Data flow::

    FrameSource (pyxy.studio.source: image, looping video, camera)
      --frames--> StudioServer (pyxy.studio.server, aiohttp; needs pyxy[studio])
                    --StudioState.process (pyxy.studio.state: Pipeline, Tracker)-->
                    JPEG + blocks --WebSocket--> the page (static/index.html, studio.js, studio.css)
      the page's messages --WebSocket--> StudioState.handle: teach, tune, undo, save, load

The state and the source are plain Python without I/O of their own and are
tested directly; the server is a thin driver around them.
"""

from pyxy.studio.files import MessageError
from pyxy.studio.source import FrameSource, open_source
from pyxy.studio.state import StudioState

__all__ = ["FrameSource", "MessageError", "StudioState", "open_source"]
