"""The meshcat viewer: live animations, static HTML and ``umsctl view`` (see docs/viewer.md).

* :mod:`umsctl.viz.server`: meshcat server process on loopback (``start_viewer``, ``Viewer``);
* :mod:`umsctl.viz.visuals`: URDF visuals as a Pinocchio GeometryModel, stand-ins for missing meshes;
* :mod:`umsctl.viz.flexible`: a flexible link as a chain of segments following w(x, t);
* :mod:`umsctl.viz.scene`: nodes, labels and camera of one drawn arm;
* :mod:`umsctl.viz.animation`: ``animate``, ``show``, ``write_html``;
* :mod:`umsctl.viz.cli`: argparse options and the entry points the ``umsctl`` CLI calls.
"""

from umsctl.viz.animation import Playback, SceneInfo, animate, show, write_html
from umsctl.viz.server import Viewer, start_viewer
from umsctl.viz.visuals import ViewerWarning

__all__ = ["animate", "show", "write_html", "start_viewer", "Viewer", "Playback", "SceneInfo",
           "ViewerWarning"]
