"""ctkit's meshcat viewer: a self-contained HTML replay of a run, and a live view.

* :func:`export_html` writes one HTML file (meshes, animation, plots; no URL, no server).
* :class:`LiveViewer` runs a meshcat server on 127.0.0.1 for a live replay, or a live view of a
  running simulation (``simulate(..., callback=viewer.follow())``).
"""

import warnings

with warnings.catch_warnings():  # meshcat 0.3.2 imports pyzmq's deprecated event loop
    warnings.filterwarnings("ignore", "zmq.eventloop.ioloop", DeprecationWarning)
    import meshcat  # noqa: F401

from ctkit.viewer.html import HtmlExport, export_html
from ctkit.viewer.live import LiveViewer
from ctkit.viewer.server import ViewerServer, ViewerServerError

__all__ = ["HtmlExport", "LiveViewer", "ViewerServer", "ViewerServerError", "export_html"]
