import numpy as np
import pytest

from roadside.sensors.topdown import render_top_down, world_to_top_down_pixel


@pytest.fixture(scope="module")
def top(world):
    return render_top_down(world, extent_m=30.0, px_per_m=8.0)


def _at(img, xy, extent=30.0, ppm=8.0):
    col, row = np.round(world_to_top_down_pixel(np.asarray(xy, dtype=float), extent, ppm)).astype(int)
    return img[row, col].astype(int)


def test_top_down_is_north_up_and_shows_the_road_layout(world, top):
    assert top.shape == (480, 480, 3) and top.dtype == np.uint8
    stripe = world.select("crosswalk")[0].mesh.triangles_center[0, :2]
    paint, asphalt = _at(top, stripe), _at(top, [0.0, 0.0])
    assert paint.mean() > asphalt.mean() + 60  # white stripe on dark asphalt
    assert abs(int(asphalt[0]) - int(asphalt[2])) < 25  # grey
    for sidewalk in world.layout.sidewalks:  # light paving, 4 m from the junction along each
        near = sidewalk.shape[np.argmin(np.linalg.norm(sidewalk.shape, axis=1))]
        away = near + 4.0 * np.sign(near) * np.abs(sidewalk.direction)
        assert _at(top, away).mean() > asphalt.mean() + 30
    # the north arm's double centre line (at x = +-0.06..0.18 m) is yellow: red, green above blue
    c = np.max([_at(top, [dx, 20.0]) for dx in (-0.12, 0.12)], axis=0)
    assert c[0] > c[2] + 40 and c[1] > c[2] + 20, c


def test_pixel_mapping_round_trip():
    px = world_to_top_down_pixel(np.array([[-30.0 + 0.0625, 30.0 - 0.0625]]), 30.0, 8.0)
    np.testing.assert_allclose(px, [[0.0, 0.0]])


def test_oversized_image_is_a_clear_error(world):
    with pytest.raises(ValueError, match="px a side"):
        render_top_down(world, extent_m=1000.0, px_per_m=10.0)


def test_torch_optimiser_after_rendering_does_not_crash(tmp_path):
    # llvmpipe's LLVM and triton's clash when triton loads after a GL context (roadside.sensors.gl)
    import subprocess
    import sys

    script = (
        "import torch\n"
        "from roadside.config import TrafficConfig\n"
        "from roadside.scene.world import build_world\n"
        "from roadside.sensors.topdown import render_top_down\n"
        "from roadside.sim.network import build_network\n"
        f"net = build_network(TrafficConfig(), {str(tmp_path)!r}).net\n"
        "render_top_down(build_world(net, TrafficConfig(), seed=0), 20.0, 4.0)\n"
        "p = torch.nn.Parameter(torch.zeros(2))\n"
        "torch.optim.AdamW([p]).step()\n"
        "print('ok')\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip().endswith("ok"), done.stderr[-2000:]
