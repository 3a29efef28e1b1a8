"""The rig's four cameras: offscreen pyrender (EGL) renders of the world and the posed vehicles.

Speed is the design constraint (Mesa's llvmpipe software rasteriser on two cores, four 640x480
views per frame), and pyrender's per-draw Python overhead is about a millisecond, so:

* the whole static world is **one** primitive (one draw call), uploaded once and kept resident;
* all vehicles of a frame are **one** primitive, re-uploaded per frame (a few thousand vertices;
  far cheaper than a draw call per vehicle and part);
* lighting (sun, sky and ground ambient, Lambert) is **baked** into vertex colours and drawn with
  pyrender's ``FLAT`` shader: no per-pixel PBR, no shadow passes;
* back faces are culled (every mesh is wound outward), no multisampling, the camera node is moved
  between the four views and one renderer is reused for everything.

Pixel convention: KITTI/OpenCV put pixel centres at integer coordinates, OpenGL at half-integers;
the principal point is shifted by half a pixel so a point projecting (Eq. 5) to ``(u, v)`` lands in
pixel ``(round(u), round(v))``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OpenGL import GL

from roadside.config import RigConfig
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
    rgba = np.concatenate([colors, np.ones((len(colors), 1))], 1).astype(np.float32)
    prim = pyrender.Primitive(positions=(verts * radius + centre).astype(np.float32), color_0=rgba,
                              indices=np.array(faces, dtype=np.uint32), mode=pyrender.constants.GLTF.TRIANGLES,
                              material=_WHITE)
    return pyrender.Mesh([prim])


_WHITE = pyrender.MetallicRoughnessMaterial(baseColorFactor=(1.0, 1.0, 1.0, 1.0), metallicFactor=0.0,
                                            roughnessFactor=1.0)


def frustum_faces(vertices: np.ndarray, faces: np.ndarray, cam_to_world: np.ndarray, intrinsics: np.ndarray,
                  width: int, height: int, znear: float) -> np.ndarray:
    """The ``faces`` (F, 3) that may be seen by a camera, nearest to it first.

    A face is dropped only when all three ``vertices`` (V, 3, world) lie outside the same plane of
    the view frustum (behind the near plane, or beyond one image border), so nothing visible is
    lost. The rest are ordered by their centroids' distance from the camera, so the depth test
    rejects the fragments of hidden faces before they are shaded.
    """
    world_to_cam = np.linalg.inv(cam_to_world)
    p = vertices.astype(np.float64) @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    f, cx, cy = intrinsics[0, 0], intrinsics[0, 2], intrinsics[1, 2]
    outside = np.stack([z < znear, x * f > (width - cx + 1) * z, x * f < -(cx + 1) * z,
                        y * f > (height - cy + 1) * z, y * f < -(cy + 1) * z], 1)  # (V, 5)
    culled = np.all(outside[faces], axis=1).any(axis=1)
    kept = faces[~culled]
    dist = np.linalg.norm(p[kept].mean(axis=1), axis=1)
    return kept[np.argsort(dist, kind="stable")]


def _mesh(vertices: np.ndarray, faces: np.ndarray, rgba: np.ndarray) -> pyrender.Mesh:
    prim = pyrender.Primitive(positions=np.ascontiguousarray(vertices, dtype=np.float32),
                              color_0=np.ascontiguousarray(rgba, dtype=np.float32),
                              indices=np.ascontiguousarray(faces, dtype=np.uint32),
                              mode=pyrender.constants.GLTF.TRIANGLES, material=_WHITE)
    return pyrender.Mesh([prim])


class _SingleSampleRenderer(pyrender.Renderer):
    """pyrender's renderer with a single-sample framebuffer (its offscreen path always uses 4x MSAA,
    which doubles the raster cost on a software rasteriser) and a float32 depth read-back."""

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
        # the forward pass draws into _main_fb_ms: point it at the single-sample buffer
        self._main_fb_ms, self._main_cb_ms, self._main_db_ms = self._main_fb, self._main_cb, self._main_db
        self._main_fb_dims = (self.viewport_width, self.viewport_height)

    def _delete_main_framebuffer(self) -> None:
        if self._main_fb is not None:
            GL.glDeleteFramebuffers(1, [self._main_fb])
            GL.glDeleteRenderbuffers(2, [self._main_cb, self._main_db])
        self._main_fb = self._main_cb = self._main_db = None
        self._main_fb_ms = self._main_cb_ms = self._main_db_ms = None
        self._main_fb_dims = (None, None)

    def _read_main_framebuffer(self, scene: pyrender.Scene, flags: int):
        # RGBA bytes and 32-bit unsigned depth are the formats llvmpipe copies without conversion
        # (RGB and float depth take 3-7x longer to read back).
        width, height = self._main_fb_dims
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._main_fb)
        depth = np.frombuffer(GL.glReadPixels(0, 0, width, height, GL.GL_DEPTH_COMPONENT, GL.GL_UNSIGNED_INT),
                              dtype=np.uint32).reshape(height, width)
        color = None
        if not flags & pyrender.RenderFlags.DEPTH_ONLY:
            color = np.frombuffer(GL.glReadPixels(0, 0, width, height, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE),
                                  dtype=np.uint8).reshape(height, width, 4)
        return color, depth

    def _sorted_mesh_nodes(self, scene: pyrender.Scene) -> list:
        # pyrender sorts back to front by node position (all ours sit at the origin); draw in the
        # order the nodes were given a ``draw_order`` instead: near things first, so the depth
        # test rejects hidden fragments early.
        return sorted((n for n in scene.mesh_nodes if n.mesh.is_visible), key=lambda n: getattr(n, "draw_order", 0))


class CameraRenderer:
    """Renders the rig's cameras: ``render(vehicles) -> (rgb, depth)``.

    Args:
        world: the static world (uploaded once).
        rig: poses and intrinsics (``roadside.rig``), Table 2 defaults.
        lighting: sun and sky.
        znear_m, zfar_m: clip planes; depth precision at 100 m is ~2 mm with the defaults.

    The renderer owns an EGL context; call :meth:`close` (or use it as a context manager) to free it.
    """

    def __init__(self, world: World, rig: RigConfig, lighting: Lighting = Lighting(), znear_m: float = 0.25,
                 zfar_m: float = 4000.0) -> None:
        self.rig = rig
        self.world = world
        self.lighting = lighting
        cam = rig.camera
        self.width, self.height = cam.width_px, cam.height_px
        self._context = offscreen_context(self.width, self.height)
        self._renderer = _SingleSampleRenderer(self.width, self.height)
        self.znear, self.zfar = znear_m, zfar_m
        self._dome_radius = zfar_m * 0.5
        self._scene = pyrender.Scene(bg_color=(*lighting.sky_horizon, 1.0), ambient_light=(0.0, 0.0, 0.0))
        k_int = camera_intrinsics(cam)
        self._poses = [camera_to_world(rig, i) @ CV_TO_GL for i in range(rig.num_cameras)]
        arrays = world.arrays()
        self._eye = np.array([*rig.pole_xy_m, rig.height_m])
        rgba = bake_lighting(arrays.vertex_normals, arrays.vertex_colors, lighting, arrays.vertices, self._eye)
        # one static mesh per camera: the world's triangles that can touch its view, nearest first
        self._static_nodes = []
        for i in range(rig.num_cameras):
            faces = frustum_faces(arrays.vertices, arrays.faces, camera_to_world(rig, i), k_int, self.width,
                                  self.height, znear_m)
            node = self._scene.add(_mesh(arrays.vertices, faces, rgba), name=f"world_{i}")
            node.draw_order = 1
            self._static_nodes.append(node)
        centre = np.array([*rig.pole_xy_m, 0.0])
        self._sky_node = self._scene.add(sky_dome(lighting, self._dome_radius, centre), name="sky")
        self._sky_node.draw_order = 2
        # +0.5: OpenCV pixel centres at integers -> OpenGL pixel centres at half-integers
        self._camera = pyrender.IntrinsicsCamera(fx=k_int[0, 0], fy=k_int[1, 1], cx=k_int[0, 2] + 0.5,
                                                 cy=k_int[1, 2] + 0.5, znear=znear_m, zfar=zfar_m)
        self._camera_node = self._scene.add(self._camera, pose=self._poses[0], name="camera")
        # depth read back as 32-bit unsigned z: metres = A / (B - z) (perspective depth inverted)
        scale = float(2**32 - 1)
        self._depth_a = np.float32(znear_m * zfar_m / (zfar_m - znear_m) * scale)
        self._depth_b = np.float32(zfar_m / (zfar_m - znear_m) * scale)
        sky_m = 0.3 * self._dome_radius
        self._sky_z = np.float32(self._depth_b - self._depth_a / sky_m)
        self._vehicle_node: pyrender.Node | None = None
        self._flags = pyrender.RenderFlags.FLAT | pyrender.RenderFlags.OFFSCREEN

    # ------------------------------------------------------------------ frame
    def set_vehicles(self, vehicles: VehicleStates | PosedVehicles, boxes: np.ndarray | None = None) -> None:
        """Replace the vehicles of the scene (one primitive for all of them, with their shadows).

        ``boxes`` (N, 7) cast the shadows when ``vehicles`` are already posed; from
        ``VehicleStates`` they are taken from the states.
        """
        if isinstance(vehicles, PosedVehicles):
            posed = vehicles
        else:
            posed, boxes = pose_vehicles(vehicles), vehicles.boxes
        if self._vehicle_node is not None:
            self._scene.remove_node(self._vehicle_node)
            self._vehicle_node = None
        if len(posed):
            verts, faces = posed.vertices, posed.faces
            rgba = bake_lighting(posed.vertex_normals, posed.vertex_colors, self.lighting, verts, self._eye)
            if self.lighting.shadows and boxes is not None:
                sv, sf = shadow_mesh(boxes, self.lighting.sun_direction)
                shade = bake_lighting(np.tile([[0.0, 0.0, 1.0]], (len(sv), 1)), np.tile([ASPHALT.color], (len(sv), 1)),
                                      self.lighting, sv, self._eye, sun=False)
                faces = np.concatenate([faces, sf + len(verts)])
                verts = np.concatenate([verts, sv])
                rgba = np.concatenate([rgba, shade])
            self._vehicle_node = self._scene.add(_mesh(verts, faces, rgba), name="vehicles")
            self._vehicle_node.draw_order = 0

    def render_view(self, k: int, depth_only: bool = False) -> tuple[np.ndarray | None, np.ndarray]:
        """Camera K of the current scene: ``rgb`` ``(H, W, 3)`` uint8 (None if ``depth_only``) and
        ``depth`` ``(H, W)`` float32 metres along the optical axis, 0 where the ray sees sky."""
        self._context.make_current()  # several renderers may share a thread
        self._scene.set_pose(self._camera_node, self._poses[k])
        for i, node in enumerate(self._static_nodes):
            node.mesh.is_visible = i == k
        flags = self._flags | (pyrender.RenderFlags.DEPTH_ONLY if depth_only else 0)
        color, zbuf = self._renderer.render(self._scene, flags)
        return (None if color is None else color[::-1, :, :3]), self._linear_depth(zbuf[::-1])

    def render(self, vehicles: VehicleStates | PosedVehicles, boxes: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """All cameras for one frame.

        Returns:
            ``rgb`` ``(K, H, W, 3)`` uint8 and ``depth`` ``(K, H, W)`` float32 metres along each
            camera's optical axis (0 where sky).
        """
        self.set_vehicles(vehicles, boxes)
        rgb = np.empty((self.rig.num_cameras, self.height, self.width, 3), dtype=np.uint8)
        depth = np.empty((self.rig.num_cameras, self.height, self.width), dtype=np.float32)
        for k in range(self.rig.num_cameras):
            c, d = self.render_view(k)
            rgb[k], depth[k] = c, d
        return rgb, depth

    def _linear_depth(self, zbuf: np.ndarray) -> np.ndarray:
        """``(H, W)`` uint32 depth buffer -> float32 metres along the optical axis, 0 for sky."""
        z = zbuf.astype(np.float32)
        d = self._depth_a / (self._depth_b - z)
        d *= z < self._sky_z  # the sky dome and the cleared background read as 0
        return d

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Free the GL resources and this renderer's context (other renderers keep theirs)."""
        if self._context is None:
            return
        self._context.make_current()
        self._renderer.delete()
        self._context.delete_context()
        self._context = None

    def __enter__(self) -> "CameraRenderer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
