"""Reading an exported viewer page: its meshcat commands and the colour of each object."""

from __future__ import annotations

import base64
import re


def scene_commands(page: str) -> list[dict]:
    """Decode the meshcat commands embedded in a static page."""
    import umsgpack

    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def object_colors(commands) -> dict[str, int]:
    """Path -> material colour (int 0xRRGGBB) of every set_object command."""
    out = {}
    for c in commands:
        if c["type"] == "set_object" and c["object"].get("materials"):
            out[c["path"]] = c["object"]["materials"][0].get("color")
    return out


def rgb_int(role) -> int:
    """A colour role's RGB as meshcat's int 0xRRGGBB."""
    r, g, b = (int(x * 255) for x in role.rgba[:3])
    return r * 256**2 + g * 256 + b
