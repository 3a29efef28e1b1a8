"""The rig's four cameras: offscreen pyrender (EGL) renders of the world and the posed vehicles.

Speed is the design constraint: Mesa's llvmpipe rasterises in software on two cores, its vertex
stage is single-threaded, and pyrender spends about a millisecond of Python per draw call. So:

* lighting (sun, sky and ground ambient, Lambert, distance haze) is **baked** into vertex colours
  and drawn with pyrender's ``FLAT`` shader: no per-pixel PBR, no shadow-map passes;
* the static world is **one** primitive uploaded once; for each camera it holds an index range of
  only the triangles that camera can see at all: first those inside its frustum, then only those
  that win at least one pixel in an ID render of the empty world (vehicles only ever hide static
  triangles, never reveal them, so the pruned world renders the same pixels), nearest first;
* all vehicles of a frame (and their sun shadows) are **one** primitive uploaded per frame, with an
  index range per camera of the vehicles inside its frustum;
* the sky dome is drawn once, when the renderer is built: each frame copies that picture in
  (the cameras never move) and draws the world and the vehicles over it;
* the four views are drawn into the tiles of one single-sample framebuffer (pyrender's offscreen
  path always multisamples 4x) and read back once, as RGBA bytes (split into colour and the instance
  alpha by OpenCV) and 32-bit unsigned depth, straight into numpy arrays: the formats llvmpipe reads
  back fastest.

Pixel convention: KITTI/OpenCV put pixel centres at integer coordinates, OpenGL at half-integers;
the principal point is shifted by half a pixel so a point projecting (Eq. 5) to ``(u, v)`` lands in
pixel ``(round(u), round(v))``.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import cv2
import numpy as np
from OpenGL import GL

from roadside.config import RigConfig
from roadside.geometry import box_corners
from roadside.rig import camera_intrinsics, camera_to_world
from roadside.scene.materials import ASPHALT
from roadside.scene.vehicles import PosedVehicles, pose_vehicles, shadow_mesh
from roadside.scene.world import World
from roadside.sensors.gl import offscreen_context, pyrender
from roadside.sim.state import VehicleStates

#: OpenCV camera axes (x right, y down, z forward) -> OpenGL camera axes (x right, y up, z back).
CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class Lighting:
    """A clear day: a sun, a sky dome and light bounced off the ground, baked per vertex.

    ``colour = albedo * (sky * (0.5 + 0.5 n_z) + ground * (0.5 - 0.5 n_z) + sun * max(0, n . s))``
    with ``s`` the direction towards the sun (azimuth counter-clockwise from east, elevation up).
    """

    sun_azimuth_deg: float = 125.0
    sun_elevation_deg: float = 48.0
    sun: float = 0.72
    sky: float = 0.46
    ground: float = 0.18
    sky_zenith: tuple[float, float, float] = (0.42, 0.60, 0.86)
    sky_horizon: tuple[float, float, float] = (0.80, 0.86, 0.92)
    haze_m: float = 900.0  # aerial perspective: colours fade to the horizon by 1 - exp(-d / haze_m)
    shadows: bool = True

    @property
    def sun_direction(self) -> np.ndarray:
        az, el = np.radians(self.sun_azimuth_deg), np.radians(self.sun_elevation_deg)
        return np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


def bake_lighting(normals: np.ndarray, colors: np.ndarray, lighting: Lighting, positions: np.ndarray | None = None,
                  eye: np.ndarray | None = None, sun: bool | np.ndarray = True) -> np.ndarray:
    """``(V, 4)`` float32 RGBA: ``(V, 3)`` albedo ``colors`` lit for ``(V, 3)`` unit ``normals`` (world frame).

    With ``positions`` (V, 3) and the ``eye`` (3,) the cameras look from, colours fade towards the
    horizon haze with distance. ``sun=False`` lights by sky and ground only (surfaces in shadow).

    >>> bake_lighting(np.array([[0.0, 0.0, 1.0]]), np.ones((1, 3)), Lighting(sun=0.0, sky=0.5, ground=0.2))
    array([[0.5, 0.5, 0.5, 1. ]], dtype=float32)
    """
    n = np.asarray(normals, dtype=np.float32)
    nz = n[:, 2:3]
    light = lighting.sky * (0.5 + 0.5 * nz) + lighting.ground * (0.5 - 0.5 * nz)
    if sun is not False:
        light = light + lighting.sun * np.clip(n @ lighting.sun_direction.astype(np.float32), 0.0, None)[:, None]
    rgb = np.asarray(colors, dtype=np.float32) * light
    if positions is not None and eye is not None:
        dist = np.linalg.norm(np.asarray(positions, dtype=np.float32) - np.asarray(eye, dtype=np.float32), axis=1)
        fade = (1.0 - np.exp(-dist / np.float32(lighting.haze_m)))[:, None]
        rgb = rgb * (1.0 - fade) + np.asarray(lighting.sky_horizon, dtype=np.float32) * fade
    rgb = np.clip(rgb, 0.0, 1.0)
    return np.concatenate([rgb, np.ones((len(rgb), 1), dtype=np.float32)], 1)


def sky_dome(lighting: Lighting, radius: float, centre: np.ndarray, segments: int = 24, rings: int = 8) -> pyrender.Mesh:
    """An inward-facing hemisphere coloured from the horizon haze up to the zenith blue."""
    el = np.radians(np.linspace(-8.0, 90.0, rings + 1))
    az = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    E, A = np.meshgrid(el, az, indexing="ij")
    verts = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], -1).reshape(-1, 3)
    t = np.clip(np.sin(E), 0.0, 1.0).reshape(-1, 1) ** 0.6
    colors = (1 - t) * np.array(lighting.sky_horizon) + t * np.array(lighting.sky_zenith)
    faces = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            faces += [[a, c, b], [b, c, d]]  # wound to face the centre
    rgba = np.concatenate([colors, np.zeros((len(colors), 1))], 1).astype(np.float32)  # alpha 0: no vehicle
    return _mesh(verts * radius + centre, np.array(faces), rgba)




def frustum_outside(points: np.ndarray, cam_to_world: np.ndarray, intrinsics: np.ndarray, width: int, height: int,
                    znear: float) -> np.ndarray:
    """``(..., 5)`` bool: is each ``(..., 3)`` world point outside each plane of a camera's frustum
    (near, right, left, bottom, top; a one-pixel margin around the image)?"""
    world_to_cam = np.linalg.inv(cam_to_world)
    p = np.asarray(points, dtype=np.float64) @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    f, cx, cy = intrinsics[0, 0], intrinsics[0, 2], intrinsics[1, 2]
    return np.stack([z < znear, x * f > (width - cx + 1) * z, x * f < -(cx + 1) * z,
                     y * f > (height - cy + 1) * z, y * f < -(cy + 1) * z], -1)


def frustum_faces(vertices: np.ndarray, faces: np.ndarray, cam_to_world: np.ndarray, intrinsics: np.ndarray,
                  width: int, height: int, znear: float) -> np.ndarray:
    """The ``faces`` (F, 3) that may be seen by a camera, nearest to it first.

    A face is dropped only when all three ``vertices`` (V, 3, world) lie outside the same plane of
    the view frustum, so nothing visible is lost. The rest are ordered by their centroids'
    distance from the camera, so the depth test rejects hidden fragments early.
    """
    outside = frustum_outside(vertices, cam_to_world, intrinsics, width, height, znear)  # (V, 5)
    kept = faces[~np.all(outside[faces], axis=1).any(axis=1)]
    eye = cam_to_world[:3, 3]
    dist = np.linalg.norm(vertices[kept].mean(axis=1) - eye, axis=1)
    return kept[np.argsort(dist, kind="stable")]


_WHITE = pyrender.MetallicRoughnessMaterial(baseColorFactor=(1.0, 1.0, 1.0, 1.0), metallicFactor=0.0,
                                            roughnessFactor=1.0)


def _primitive(vertices: np.ndarray, faces: np.ndarray, rgba: np.ndarray) -> pyrender.Primitive:
    return pyrender.Primitive(positions=np.ascontiguousarray(vertices, dtype=np.float32),
                              color_0=np.ascontiguousarray(rgba, dtype=np.float32),
                              indices=np.ascontiguousarray(faces, dtype=np.uint32),
                              mode=pyrender.constants.GLTF.TRIANGLES, material=_WHITE)


def _mesh(vertices: np.ndarray, faces: np.ndarray, rgba: np.ndarray) -> pyrender.Mesh:
    return pyrender.Mesh([_primitive(vertices, faces, rgba)])


@dataclass
class _Batch:
    """A primitive and, per camera, the ``(first_face, num_faces)`` range of its index buffer to draw."""

    mesh: pyrender.Mesh
    ranges: list[tuple[int, int]]


def _batch(vertices: np.ndarray, rgba: np.ndarray, face_lists: list[np.ndarray]) -> _Batch:
    """One primitive whose index buffer is the cameras' face lists one after the other."""
    starts = np.cumsum([0] + [len(f) for f in face_lists])
    faces = np.concatenate(face_lists) if face_lists else np.zeros((0, 3), dtype=np.int64)
    return _Batch(_mesh(vertices, faces, rgba), [(int(a), int(b - a)) for a, b in zip(starts[:-1], starts[1:])])


class _TileRenderer(pyrender.Renderer):
    """pyrender's renderer, drawing index ranges of primitives into the tiles of one single-sample
    framebuffer, with one read-back of the whole buffer."""

    def _configure_main_framebuffer(self) -> None:
        if self._main_fb is not None and self._main_fb_dims == (self.viewport_width, self.viewport_height):
            return
        self._delete_main_framebuffer()
        self._main_cb, self._main_db = GL.glGenRenderbuffers(2)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, self._main_cb)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA, self.viewport_width, self.viewport_height)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, self._main_db)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH_COMPONENT24, self.viewport_width, self.viewport_height)
        self._main_fb = GL.glGenFramebuffers(1)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self._main_fb)
        GL.glFramebufferRenderbuffer(GL.GL_DRAW_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, self._main_cb)
        GL.glFramebufferRenderbuffer(GL.GL_DRAW_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, self._main_db)
        # pyrender's own passes draw into _main_fb_ms: point it at the single-sample buffer
        self._main_fb_ms, self._main_cb_ms, self._main_db_ms = self._main_fb, self._main_cb, self._main_db
        self._main_fb_dims = (self.viewport_width, self.viewport_height)

    def _delete_main_framebuffer(self) -> None:
        if self._main_fb is not None:
            GL.glDeleteFramebuffers(1, [self._main_fb])
            GL.glDeleteRenderbuffers(2, [self._main_cb, self._main_db])
        self._main_fb = self._main_cb = self._main_db = None
        self._main_fb_ms = self._main_cb_ms = self._main_db_ms = None
        self._main_fb_dims = (None, None)

    def _read_main_framebuffer(self, scene: pyrender.Scene, flags: int, rows: tuple[int, int] | None = None,
                               alpha: bool = False):
        width, height = self._main_fb_dims
        y0, n = rows if rows is not None else (0, height)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._main_fb)
        depth = np.empty((n, width), dtype=np.uint32)  # read straight into numpy: no bytes object in between
        GL.glReadPixels(0, y0, width, n, GL.GL_DEPTH_COMPONENT, GL.GL_UNSIGNED_INT, depth)
        color = a = None
        if not flags & pyrender.RenderFlags.DEPTH_ONLY or alpha:
            # one RGBA read (llvmpipe's own layout, a copy), split by OpenCV: 2.5 ms for four views,
            # against 6 ms for separate RGB and alpha reads (and 14 ms for numpy's [..., :3] copy)
            rgba = np.empty((n, width, 4), dtype=np.uint8)
            GL.glReadPixels(0, y0, width, n, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, rgba)
            if not flags & pyrender.RenderFlags.DEPTH_ONLY:
                color = cv2.cvtColor(rgba, cv2.COLOR_RGBA2RGB)
            if alpha:
                a = np.ascontiguousarray(rgba[..., 3])
        if alpha:
            return color, depth, a
        return color, depth

    def _copy_color(self, source: int, target: int) -> None:
        w, h = self._main_fb_dims
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, source)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, target)
        GL.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL.GL_COLOR_BUFFER_BIT, GL.GL_NEAREST)

    def keep_color(self) -> tuple[int, int]:
        """A copy of the main framebuffer's colour in a framebuffer of its own, ``(framebuffer, renderbuffer)``,
        for :meth:`render_tiles`' ``background`` (the caller deletes both)."""
        w, h = self._main_fb_dims
        cb = GL.glGenRenderbuffers(1)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, cb)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA, w, h)
        fb = GL.glGenFramebuffers(1)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, fb)
        GL.glFramebufferRenderbuffer(GL.GL_DRAW_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, cb)
        self._copy_color(self._main_fb, fb)
        return fb, cb

    def render_tiles(self, scene: pyrender.Scene, tiles: list, width: int, height: int, flags: int,
                     clear: tuple[float, float, float, float], rows: tuple[int, int] | None = None,
                     alpha: bool = False, background: int | None = None):
        """Draw views into tiles of the framebuffer and read the buffer back.

        The projection is flipped vertically (and front faces are clockwise to match), so each
        tile holds its image top row first in memory: a tile stacked at ``y0`` is read back as rows
        ``y0 .. y0 + height`` of the returned arrays, ready to use without flipping.

        Args:
            scene: holds the meshes (uploaded on first use) and the camera (its projection).
            tiles: per view ``(x0, y0, camera_pose, draws)``: the tile's lower-left corner (GL window
                coordinates), the OpenGL camera pose, and ``(mesh, first_face, num_faces)`` draws.
            width, height: the tile size.
            flags: pyrender render flags (``FLAT``, optionally ``DEPTH_ONLY``).
            clear: background colour.
            rows: ``(first_row, num_rows)`` of the buffer to read back (default: all).
            alpha: also read back the alpha channel (uint8), which carries instance ids.
            background: a framebuffer of the same size whose colour is copied in (``glBlitFramebuffer``)
                instead of clearing the colour to ``clear``; depth is cleared either way.

        Returns:
            RGB uint8 (None with ``DEPTH_ONLY``) and uint32 depth of the rows read, and the alpha
            bytes when ``alpha``.
        """
        self._update_context(scene, flags)
        self._configure_main_framebuffer()
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self._main_fb)
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glDepthRange(0.0, 1.0)
        GL.glDisable(GL.GL_MULTISAMPLE)
        GL.glDisable(GL.GL_BLEND)
        GL.glEnable(GL.GL_CULL_FACE)
        GL.glCullFace(GL.GL_BACK)
        GL.glFrontFace(GL.GL_CW)  # the flipped projection mirrors the winding
        GL.glPolygonMode(GL.GL_FRONT_AND_BACK, GL.GL_FILL)
        GL.glViewport(0, 0, self.viewport_width, self.viewport_height)
        GL.glClearColor(*clear)
        if background is None:
            GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        else:
            self._copy_color(background, self._main_fb)
            GL.glClear(GL.GL_DEPTH_BUFFER_BIT)
        proj = np.diag([1.0, -1.0, 1.0, 1.0]) @ scene.main_camera_node.camera.get_projection_matrix(width=width,
                                                                                                 height=height)
        program = None
        for x0, y0, pose, draws in tiles:
            GL.glViewport(x0, y0, width, height)
            view = np.linalg.inv(pose)
            for mesh, first, count in draws:
                if count == 0:
                    continue
                primitive = mesh.primitives[0]
                program = self._get_primitive_program(primitive, flags, pyrender.constants.ProgramFlags.USE_MATERIAL)
                program._bind()
                program.set_uniform("V", view)
                program.set_uniform("P", proj)
                program.set_uniform("M", np.eye(4))
                program.set_uniform("material.base_color_factor", np.ones(4))
                primitive._bind()
                GL.glDrawElements(GL.GL_TRIANGLES, 3 * count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(12 * first))
                primitive._unbind()
            GL.glFlush()  # hand this view to the rasteriser threads while the next is submitted
        if program is not None:
            program._unbind()
        GL.glFrontFace(GL.GL_CCW)
        return self._read_main_framebuffer(scene, flags, rows, alpha)


@dataclass(frozen=True)
class CameraFrame:
    """The four views of one frame.

    Attributes:
        rgb: ``(K, H, W, 3)`` uint8.
        depth: ``(K, H, W)`` float32 metres along each camera's optical axis, 0 where sky.
        instance: ``(K, H, W)`` int32 index of the vehicle (row of the frame's ``VehicleStates``)
            seen in each pixel, -1 for the static world and sky, -2 for a vehicle beyond the 254 one
            view can tell apart; None when not requested.
    """

    rgb: np.ndarray
    depth: np.ndarray
    instance: np.ndarray | None = None


class CameraRenderer:
    """Renders the rig's cameras: ``render(vehicles) -> (rgb, depth)``.

    Args:
        world: the static world (uploaded once).
        rig: poses and intrinsics (``roadside.rig``), Table 2 defaults.
        lighting: sun, sky, haze and vehicle shadows.
        znear_m, zfar_m: clip planes; depth precision at 100 m is ~2 mm with the defaults.
        prune_hidden: draw per camera only the static triangles its ID render shows (same image,
            fewer triangles); off, every triangle inside the camera's frustum is drawn.

    The renderer owns an EGL context; call :meth:`close` (or use it as a context manager) to free it.
    """

    def __init__(self, world: World, rig: RigConfig, lighting: Lighting = Lighting(), znear_m: float = 0.25,
                 zfar_m: float = 4000.0, prune_hidden: bool = True) -> None:
        self.rig = rig
        self.prune_hidden = prune_hidden
        self.world = world
        self.lighting = lighting
        cam = rig.camera
        self.width, self.height = cam.width_px, cam.height_px
        self.num_cameras = rig.num_cameras
        self.znear, self.zfar = znear_m, zfar_m
        # the views are stacked in one framebuffer, camera K in rows K*H .. (K+1)*H, top row first
        self._context = offscreen_context(self.width, self.height * self.num_cameras)
        self._renderer = _TileRenderer(self.width, self.height * self.num_cameras)
        self._scene = pyrender.Scene(bg_color=(*lighting.sky_horizon, 1.0), ambient_light=(0.0, 0.0, 0.0))
        self._k = camera_intrinsics(cam)
        self._cam_to_world = [camera_to_world(rig, i) for i in range(self.num_cameras)]
        self._poses = [T @ CV_TO_GL for T in self._cam_to_world]
        # +0.5: OpenCV pixel centres at integers -> OpenGL pixel centres at half-integers
        self._camera = pyrender.IntrinsicsCamera(fx=self._k[0, 0], fy=self._k[1, 1], cx=self._k[0, 2] + 0.5,
                                                 cy=self._k[1, 2] + 0.5, znear=znear_m, zfar=zfar_m)
        self._scene.add(self._camera, pose=self._poses[0])
        self._flags = pyrender.RenderFlags.FLAT | pyrender.RenderFlags.OFFSCREEN
        self._eye = np.array([*rig.pole_xy_m, rig.height_m])
        self._dome_radius = zfar_m * 0.5
        self._sky = sky_dome(lighting, self._dome_radius, np.array([*rig.pole_xy_m, 0.0]))
        self._scene.add(self._sky)
        self._static = self._build_static(world)
        self._background_fb, self._background_cb = self._render_background()
        self._scene.add(self._static.mesh)
        self._vehicles: _Batch | None = None
        self._vehicle_node: pyrender.Node | None = None
        self._instance_ids: list[np.ndarray] = [np.zeros(0, dtype=np.int32)] * self.num_cameras
        # depth read back as 32-bit unsigned z: metres = A / (B - z) (perspective depth inverted)
        scale = float(2**32 - 1)
        self._depth_a = np.float32(znear_m * zfar_m / (zfar_m - znear_m) * scale)
        self._depth_b = np.float32(zfar_m / (zfar_m - znear_m) * scale)
        self._sky_z = np.float32(self._depth_b - self._depth_a / (0.3 * self._dome_radius))

    # ------------------------------------------------------------------ static world
    def _build_static(self, world: World) -> _Batch:
        a = world.arrays()
        rgba = bake_lighting(a.vertex_normals, a.vertex_colors, self.lighting, a.vertices, self._eye)
        rgba[:, 3] = 0.0  # alpha carries instance ids: 0 is the world
        chunks = [frustum_faces(a.vertices, a.faces, T, self._k, self.width, self.height, self.znear)
                  for T in self._cam_to_world]
        if self.prune_hidden:
            chunks = [c[np.sort(v)] for c, v in zip(chunks, self._visible_faces(a.vertices, chunks))]
        return _batch(a.vertices, rgba, chunks)

    def _visible_faces(self, vertices: np.ndarray, chunks: list[np.ndarray]) -> list[np.ndarray]:
        """Per camera, which of its ``chunks`` faces win at least one pixel of the empty world
        (an ID render: each face's index + 1 as its flat colour, in the same draw order)."""
        tri_verts = [vertices[c].reshape(-1, 3) for c in chunks]
        ids = [np.arange(1, len(c) + 1) for c in chunks]
        rgba = [np.stack([(i & 255), (i >> 8) & 255, (i >> 16) & 255, np.full_like(i, 255)], 1).repeat(3, 0) / 255.0
                for i in ids]
        offsets = np.cumsum([0] + [len(v) for v in tri_verts])
        faces = [np.arange(3 * len(c)).reshape(-1, 3) + o for c, o in zip(chunks, offsets[:-1])]
        batch = _batch(np.concatenate(tri_verts), np.concatenate(rgba), faces)
        node = self._scene.add(batch.mesh)
        tiles = [(*self._tile(k), self._poses[k], [(batch.mesh, *batch.ranges[k])]) for k in range(self.num_cameras)]
        color, _ = self._renderer.render_tiles(self._scene, tiles, self.width, self.height, self._flags, (0, 0, 0, 0))
        self._scene.remove_node(node)
        out = []
        for k in range(self.num_cameras):
            c = self._cut(color, k).astype(np.int64)
            seen = np.unique(c[..., 0] + (c[..., 1] << 8) + (c[..., 2] << 16))
            out.append(seen[seen > 0] - 1)
        return out

    def _render_background(self) -> tuple[int, int]:
        """The sky dome alone in every tile, kept in a framebuffer of its own: ``(framebuffer, colour buffer)``.

        The cameras never move, so the sky behind the scene is the same picture every frame. Each frame
        copies it in (about 1 ms for the four views) instead of filling the dome's pixels again behind
        the scene (about 6 ms). The images are the same: the dome, 2 km away, was drawn last and
        showed only where nothing nearer was, and those pixels keep the copied sky; depth is cleared
        to the far plane there, which reads as sky (0 m) as the dome's depth did.
        """
        n = len(self._sky.primitives[0].indices)
        tiles = [(*self._tile(k), self._poses[k], [(self._sky, 0, n)]) for k in range(self.num_cameras)]
        self._renderer.render_tiles(self._scene, tiles, self.width, self.height, self._flags,
                                    (*self.lighting.sky_horizon, 0.0))
        return self._renderer.keep_color()

    @property
    def static_triangles(self) -> list[int]:
        """Triangles of the static world drawn for each camera (after frustum and visibility pruning)."""
        return [count for _, count in self._static.ranges]

    # ------------------------------------------------------------------ vehicles
    def set_vehicles(self, vehicles: VehicleStates | PosedVehicles, boxes: np.ndarray | None = None) -> None:
        """Replace the frame's vehicles (one primitive for all of them and their shadows).

        Each camera gets the vertices of the vehicles inside its frustum, their alpha holding a
        per-camera instance id (1..254; 0 is the world), so a view's alpha channel is an instance
        mask. ``boxes`` (N, 7) cull and cast shadows when ``vehicles`` are already posed; with
        ``VehicleStates`` they are taken from the states. Without boxes every camera draws every
        vehicle and there are no shadows.
        """
        if isinstance(vehicles, PosedVehicles):
            posed = vehicles
        else:
            posed, boxes = pose_vehicles(vehicles), vehicles.boxes
        if self._vehicle_node is not None:
            self._scene.remove_node(self._vehicle_node)
            self._vehicle_node, self._vehicles = None, None
        self._instance_ids = [np.zeros(0, dtype=np.int32)] * self.num_cameras
        if not len(posed):
            return
        n = int(posed.vertex_instance.max()) + 1
        verts, faces = posed.vertices, posed.faces
        v_owner, f_owner = posed.vertex_instance, posed.face_instance
        rgb = bake_lighting(posed.vertex_normals, posed.vertex_colors, self.lighting, verts, self._eye)[:, :3]
        is_vehicle = np.ones(len(verts), dtype=bool)
        seen = np.ones((self.num_cameras, n), dtype=bool)
        if boxes is not None:
            boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
            if len(boxes) != n:
                raise ValueError(f"{len(boxes)} boxes for {n} posed vehicles: pass the frame's own boxes")
            if self.lighting.shadows:
                sv, sf = shadow_mesh(boxes, self.lighting.sun_direction)
                shade = bake_lighting(np.tile([[0.0, 0.0, 1.0]], (len(sv), 1)), np.tile([ASPHALT.color], (len(sv), 1)),
                                      self.lighting, sv, self._eye, sun=False)[:, :3]
                f_owner = np.concatenate([f_owner, np.repeat(np.arange(len(boxes)), 12)])
                v_owner = np.concatenate([v_owner, np.repeat(np.arange(len(boxes)), 24)])
                faces = np.concatenate([faces, sf + len(verts)])
                verts = np.concatenate([verts, sv])
                rgb = np.concatenate([rgb, shade])
                is_vehicle = np.concatenate([is_vehicle, np.zeros(len(sv), dtype=bool)])
            # a vehicle (with its shadow's reach) is culled where all 8 corners and the shadow's
            # far corners lie outside one frustum plane
            reach = box_corners(boxes)
            offset = -(self.lighting.sun_direction[:2] / max(self.lighting.sun_direction[2], 0.05))
            shadow_tip = reach[:, :4].copy()
            shadow_tip[..., :2] += offset * boxes[:, 5:6, None]
            pts = np.concatenate([reach, shadow_tip], 1)  # (N, 12, 3)
            for k, T in enumerate(self._cam_to_world):
                out = frustum_outside(pts, T, self._k, self.width, self.height, self.znear)  # (N, 12, 5)
                seen[k] = ~np.all(out, axis=1).any(axis=1)
        all_v, all_c, lists, start = [], [], [], 0
        for k in range(self.num_cameras):
            ids = np.flatnonzero(seen[k]).astype(np.int32)
            local = np.zeros(n, dtype=np.float32)
            local[ids] = np.minimum(np.arange(1, len(ids) + 1), 255)
            vmask = seen[k][v_owner]
            remap = np.cumsum(vmask) - 1 + start
            alpha = np.where(is_vehicle[vmask], local[v_owner[vmask]], 0.0) / 255.0
            all_v.append(verts[vmask])
            all_c.append(np.concatenate([rgb[vmask], alpha[:, None]], 1))
            lists.append(remap[faces[seen[k][f_owner]]])
            start += int(vmask.sum())
            self._instance_ids[k] = ids
        self._vehicles = _batch(np.concatenate(all_v), np.concatenate(all_c), lists)
        self._vehicle_node = self._scene.add(self._vehicles.mesh)

    def _instance_mask(self, alpha: np.ndarray, k: int, out: np.ndarray | None = None) -> np.ndarray:
        """Alpha bytes of camera K -> ``(H, W)`` int32 vehicle index, -1 for the world and sky, -2 for
        a vehicle past the 254 one view can name."""
        lut = np.full(256, -1, dtype=np.int32)
        ids = self._instance_ids[k] if self._vehicles is not None else np.zeros(0, dtype=np.int32)
        lut[1:1 + min(len(ids), 254)] = ids[:254]
        if len(ids) > 254:
            lut[255] = -2
        return np.take(lut, alpha, out=out)

    # ------------------------------------------------------------------ drawing
    def _tile(self, k: int) -> tuple[int, int]:
        return 0, k * self.height

    def _cut(self, buffer: np.ndarray, k: int) -> np.ndarray:
        return buffer[k * self.height:(k + 1) * self.height]

    def _draw(self, cameras: list[int], flags: int, rows: tuple[int, int] | None = None, alpha: bool = False):
        self._context.make_current()  # several renderers may share a thread
        tiles = []
        for k in cameras:
            draws = []
            if self._vehicles is not None:
                draws.append((self._vehicles.mesh, *self._vehicles.ranges[k]))
            draws.append((self._static.mesh, *self._static.ranges[k]))
            tiles.append((*self._tile(k), self._poses[k], draws))
        return self._renderer.render_tiles(self._scene, tiles, self.width, self.height, flags,
                                           (*self.lighting.sky_horizon, 0.0), rows, alpha, self._background_fb)

    def render_view(self, k: int, depth_only: bool = False) -> tuple[np.ndarray | None, np.ndarray]:
        """Camera K of the current scene: ``rgb`` ``(H, W, 3)`` uint8 (None if ``depth_only``) and
        ``depth`` ``(H, W)`` float32 metres along the optical axis, 0 where the ray sees sky."""
        flags = self._flags | (pyrender.RenderFlags.DEPTH_ONLY if depth_only else 0)
        color, zbuf = self._draw([k], flags, rows=(k * self.height, self.height))
        return color, self._linear_depth(zbuf)

    def render(self, vehicles: VehicleStates | PosedVehicles, boxes: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """All cameras for one frame (drawn together, read back once).

        Args:
            vehicles: the frame's vehicles, or their already posed meshes (then pass ``boxes``).
            boxes: ``(N, 7)`` world boxes of posed vehicles (culling and shadows).

        Returns:
            ``rgb`` ``(K, H, W, 3)`` uint8 and ``depth`` ``(K, H, W)`` float32 metres along each
            camera's optical axis (0 where sky).
        """
        frame = self.render_frame(vehicles, boxes, instances=False)
        return frame.rgb, frame.depth

    def render_frame(self, vehicles: VehicleStates | PosedVehicles, boxes: np.ndarray | None = None,
                     instances: bool = True) -> "CameraFrame":
        """Like :meth:`render`, plus (with ``instances``) each view's instance mask (~2 ms more)."""
        self.set_vehicles(vehicles, boxes)
        K, H, W = self.num_cameras, self.height, self.width
        out = self._draw(list(range(K)), self._flags, alpha=instances)
        color, zbuf = out[0], out[1]
        depth = self._linear_depth(zbuf).reshape(K, H, W)
        rgb = color.reshape(K, H, W, 3)  # writable, owns its memory
        mask = None
        if instances:
            alpha = out[2].reshape(K, H, W)
            mask = np.empty((K, H, W), dtype=np.int32)
            for k in range(K):
                self._instance_mask(alpha[k], k, out=mask[k])
        return CameraFrame(rgb, depth, mask)

    def _linear_depth(self, zbuf: np.ndarray) -> np.ndarray:
        """uint32 depth buffer -> float32 metres along the optical axis, 0 for sky (in place, 4 passes)."""
        d = zbuf.astype(np.float32)
        sky = d >= self._sky_z  # the sky dome and the cleared background read as 0
        np.subtract(self._depth_b, d, out=d)
        np.divide(self._depth_a, d, out=d)
        d[sky] = 0.0
        return d

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Free the GL resources and this renderer's context (other renderers keep theirs)."""
        if self._context is None:
            return
        self._context.make_current()
        GL.glDeleteFramebuffers(1, [self._background_fb])
        GL.glDeleteRenderbuffers(1, [self._background_cb])
        self._renderer.delete()
        self._context.delete_context()
        self._context = None

    def __enter__(self) -> "CameraRenderer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
