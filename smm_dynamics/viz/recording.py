"""A meshcat window that records the scene in-process and writes it as a self-contained HTML page.

:class:`RecordingWindow` keeps the scene tree exactly as meshcat's server does (last object,
properties, transform and animation per path), optionally forwarding each command to a live
window, so ``--html`` pages and tests need no server. :func:`scene_html` packs the tree with
meshcat's own ``main.min.js`` into one page that runs offline; the commands are decoded
synchronously in order, and a URL fragment ``#t=SECONDS`` pauses the animation at that time
(``&gui=0`` hides the control panel), which makes screenshots reproducible.
"""

from __future__ import annotations

import base64
import os
from pathlib import Path
from typing import Any

import meshcat
import meshcat.servers.zmqserver as zmqserver
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

from smm_dynamics import _io
from smm_dynamics.exceptions import InvalidParameter, OutputError

__all__ = ["RecordingWindow", "check_page_path", "recording_visualizer", "scene_html", "write_page"]

_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>{mainminjs}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var smm_commands = [{commands}];
for (const b64 of smm_commands) {{
  const bin = atob(b64); const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  viewer.handle_command_bytearray(bytes);
}}
(function () {{
  const args = new URLSearchParams(window.location.hash.slice(1));
  if (args.has("t")) {{
    viewer.animator.pause();
    viewer.animator.seek(parseFloat(args.get("t")));
  }}
  if (args.get("gui") === "0") viewer.gui.domElement.style.display = "none";
}})();
</script>
</body>
</html>
"""


class RecordingWindow(meshcat.visualizer.ViewerWindow):
    """A meshcat window that keeps the scene tree; forwards commands to ``forward`` if given.

    Args:
        forward: A live window (``meshcat.Visualizer(...).window``) to send every command to.
    """

    def __init__(self, forward: Any = None) -> None:
        self.tree = SceneTree()
        self.forward = forward
        self.zmq_url = getattr(forward, "zmq_url", "")
        self.web_url = getattr(forward, "web_url", "")
        self.server_proc = getattr(forward, "server_proc", None)

    def send(self, command: Any) -> None:
        """Record ``command`` (a meshcat command object) in the tree, then forward it."""
        data = command.lower()
        cmd = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        node = find_node(self.tree, path)
        if cmd == "set_object":
            node.object, node.properties = packed, []
        elif cmd == "set_transform":
            node.transform = packed
        elif cmd == "set_property":
            node.properties.append(packed)
        elif cmd == "set_animation":
            node.animation = packed
        elif cmd == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        if self.forward is not None:
            self.forward.send(command)

    def commands(self) -> list[bytes]:
        """The msgpack commands that rebuild the scene, in meshcat's order."""
        out: list[bytes] = []
        for node in walk(self.tree):
            out += [node.object] if node.object is not None else []
            out += list(node.properties)
            out += [node.transform] if node.transform is not None else []
            out += [node.animation] if node.animation is not None else []
        return out

    def get_scene(self) -> str:
        """The recorded scene as a self-contained HTML page (what ``Visualizer.static_html`` returns)."""
        return scene_html(self.commands())

    def request_web_url(self) -> str:
        """The forwarded window's page, or ``""``."""
        return self.web_url


def scene_html(commands: list[bytes], title: str = "smm_dynamics scene") -> str:
    """A self-contained HTML page replaying msgpack meshcat ``commands`` (needs no server)."""
    with open(os.path.join(zmqserver.VIEWER_ROOT, "main.min.js"), encoding="utf-8") as f:
        js = f.read()
    blobs = ",\n".join('"' + base64.b64encode(c).decode("ascii") + '"' for c in commands)
    return _PAGE.format(title=title, mainminjs=js.replace("</script>", "<\\/script>"), commands=blobs)


def recording_visualizer(forward: meshcat.Visualizer | None = None) -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` drawing into a :class:`RecordingWindow` (and into ``forward``'s window)."""
    return meshcat.Visualizer(window=RecordingWindow(None if forward is None else forward.window))


def check_page_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path if it is new or a regular file (a device, FIFO or folder is never replaced).

    Raises:
        InvalidParameter: ``path`` is not a non-empty str or os.PathLike.
        OutputError: ``path`` exists and is not a regular file.
    """
    if not isinstance(path, (str, os.PathLike)) or isinstance(os.fspath(path), bytes) or not os.fspath(path):
        raise InvalidParameter("path", path, "must be a file name (str or os.PathLike)")
    p = Path(path)
    if p.exists() and not p.is_file():
        raise OutputError(str(p), "exists and is not a regular file (device, FIFO or folder); not replaced")
    return p


def write_page(path: str | os.PathLike[str], html: str) -> Path:
    """Write an HTML page atomically to a new path or over a regular file (:func:`check_page_path`)."""
    return _io.write_text(check_page_path(path), html)
