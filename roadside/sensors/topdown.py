"""A bird's-eye image of the static world: the background of the twin's BEV view (Fig. 5a).

An orthographic camera looks straight down on the pole's position: north is up, east is right.
Pixel ``(row, col)`` covers the world square centred at
``x = x0 - extent_m + (col + 0.5) / px_per_m``, ``y = y0 + extent_m - (row + 0.5) / px_per_m``
(``(x0, y0)`` the centre, the pole by default); :func:`world_to_top_down_pixel` maps points.
"""

from __future__ import annotations

import numpy as np

from roadside.scene.world import World
from roadside.sensors.camera import Lighting, _mesh, _TileRenderer, bake_lighting
from roadside.sensors.gl import offscreen_context, pyrender


def world_to_top_down_pixel(xy: np.ndarray, extent_m: float, px_per_m: float,
                            centre: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """``(..., 2)`` world ``(x, y)`` metres -> ``(..., 2)`` ``(col, row)`` pixel coordinates of
    :func:`render_top_down` (pixel centres at integers).

    >>> world_to_top_down_pixel(np.array([[0.0, 0.0], [-10.0, 10.0]]), 10.0, 2.0).tolist()
    [[19.5, 19.5], [-0.5, -0.5]]
    """
    xy = np.asarray(xy, dtype=np.float64)
    col = (xy[..., 0] - centre[0] + extent_m) * px_per_m - 0.5
    row = (centre[1] + extent_m - xy[..., 1]) * px_per_m - 0.5
    return np.stack([col, row], -1)


def render_top_down(world: World, extent_m: float, px_per_m: float, lighting: Lighting = Lighting(),
                    centre: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """``(S, S, 3)`` uint8 orthographic top view of ``world``, ``S = round(2 * extent_m * px_per_m)``.

    Raises ValueError for an image over 8192 pixels a side.
    """
    size = int(round(2 * extent_m * px_per_m))
    if not 16 <= size <= 8192:
        raise ValueError(f"top-down image of {size} px a side (extent {extent_m} m x {px_per_m} px/m): "
                         "need 16 to 8192")
    a = world.arrays()
    rgba = bake_lighting(a.vertex_normals, a.vertex_colors, lighting)
    scene = pyrender.Scene(bg_color=(*lighting.sky_horizon, 1.0), ambient_light=(0.0, 0.0, 0.0))
    scene.add(_mesh(a.vertices, a.faces, rgba))
    top = float(a.vertices[:, 2].max()) + 10.0
    pose = np.eye(4)
    pose[:3, 3] = (centre[0], centre[1], top)
    scene.add(pyrender.OrthographicCamera(xmag=extent_m, ymag=extent_m, znear=1.0, zfar=top + 10.0), pose=pose)
    context = offscreen_context(size, size)
    renderer = _TileRenderer(size, size)
    try:
        color, _ = renderer.render(scene, pyrender.RenderFlags.FLAT | pyrender.RenderFlags.OFFSCREEN)
        return np.ascontiguousarray(color[::-1, :, :3])
    finally:
        context.make_current()
        renderer.delete()
        context.delete_context()
