"""The simulator layer: rendering against analytic ray casts, physics, isolation, determinism."""

import numpy as np
import pytest
import trimesh
from conftest import RENDERERS

from p2p_data.camera import (
    Camera,
    Intrinsics,
    depth_to_world_points,
    look_at,
    pixel_grid,
    world_to_pixels,
)
from p2p_data.errors import ConfigError
from p2p_data.geometry import euler_to_matrix, invert_transform, make_transform, transform_points
from p2p_data.sim.world import SimConfig, SimEnv

BOX_HALF = np.array([0.05, 0.08, 0.04])
BOX_POSE = make_transform(euler_to_matrix([0.3, 0.2, 0.7]), [0.05, -0.02, 0.1])
EYES = [([0.5, 0.3, 0.4], (0, 0, 1)), ([-0.3, -0.4, 0.5], (0, 0, 1)),
        ([0.45, -0.35, 0.15], (0, 0, 1)), ([0.0, 0.0, 0.7], (0, 1, 0))]


def box_sdf(points_box: np.ndarray) -> np.ndarray:
    """Signed distance (m) of box-frame points to the box surface."""
    q = np.abs(points_box) - BOX_HALF
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def ray_cast_box(cam: Camera) -> np.ndarray:
    """Analytic z-depth image of the box alone (0 where the pixel-centre ray misses)."""
    intr = cam.intrinsics
    u, v = pixel_grid(intr)
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], -1)
    T_box_cam = invert_transform(BOX_POSE) @ cam.T_world_cam
    origin, dirs = T_box_cam[:3, 3], rays.reshape(-1, 3) @ T_box_cam[:3, :3].T
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-BOX_HALF - origin) / dirs, (BOX_HALF - origin) / dirs
    t_in = np.nanmax(np.minimum(t1, t2), axis=1)
    t_out = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (t_out >= t_in) & (t_in > 0)
    return np.where(hit, t_in, 0.0).reshape(intr.height, intr.width)  # ray z-component is 1


@pytest.fixture(params=RENDERERS)
def box_env(request):
    with SimEnv(SimConfig(renderer=request.param)) as env:
        body = env.add_box(BOX_HALF, BOX_POSE, rgba=(1, 0, 0, 1))
        yield env, body


def _box_views(env):
    """The box scene rendered from every camera in EYES: ``(camera, frame)`` pairs."""
    intr = Intrinsics.from_fov(96, 72, 60.0)
    for eye, up in EYES:
        cam = Camera(intr, look_at(eye, [0.03, -0.02, 0.08], up))
        yield cam, env.render(cam)


def test_box_unprojects_onto_its_surface_and_reprojects_to_its_pixels(box_env):
    env, body = box_env
    for cam, frame in _box_views(env):
        intr = cam.intrinsics
        assert frame.rgb.shape == (72, 96, 3) and frame.rgb.dtype == np.uint8
        assert frame.depth.dtype == np.float32 and frame.seg.dtype == np.int32
        assert set(np.unique(frame.seg)) <= {-1, body}
        pts, uv = depth_to_world_points(frame.depth, intr, cam.T_world_cam)
        assert len(pts) > 100
        dist = np.abs(box_sdf(transform_points(invert_transform(BOX_POSE), pts)))
        assert dist.max() < 0.002, f"points off the box surface by {dist.max() * 1000:.2f} mm"
        back, _ = world_to_pixels(pts, intr, cam.T_world_cam)
        assert np.abs(back - uv).max() < 0.5


def test_rendered_mask_and_depth_match_analytic_ray_cast(box_env):
    """Pins the pixel convention: pixel (u, v) sees the ray through its centre."""
    env, body = box_env
    for cam, frame in _box_views(env):
        expected = ray_cast_box(cam)
        mask, hit = frame.seg == body, expected > 0
        assert (mask != hit).sum() <= 2, "mask differs from the analytic silhouette"
        both = mask & hit
        assert np.abs(frame.depth[both] - expected[both]).max() < 0.001
        assert (frame.depth[~mask] == 0).all()


def test_a_half_pixel_convention_error_fails_the_silhouette_bound(box_env):
    """Negative control: the analytic cast with pixel centres at +0.5 (another convention)
    differs from the render on more pixels than the bound allows, in some view."""
    env, body = box_env
    worst = 0
    for cam, frame in _box_views(env):
        i = cam.intrinsics
        shifted = Camera(Intrinsics(i.width, i.height, i.fx, i.fy, i.cx + 0.5, i.cy + 0.5),
                         cam.T_world_cam)
        worst = max(worst, int(((frame.seg == body) != (ray_cast_box(shifted) > 0)).sum()))
    assert worst > 2


@pytest.mark.parametrize("renderer", RENDERERS)
def test_sphere_and_cylinder_render_at_their_true_surface(renderer):
    """Curved primitives are drawn from fine meshes, so depth matches the collision shape."""
    intr = Intrinsics.from_fov(64, 48, 40.0)
    cam = Camera(intr, look_at([0.35, 0.0, 0.05], [0.0, 0.0, 0.05]))
    with SimEnv(SimConfig(renderer=renderer)) as env:
        sphere = env.add_sphere(0.05, make_transform(translation=[0, 0, 0.05]))
        frame = env.render(cam)
        env.remove(sphere)
        cyl = env.add_cylinder(0.04, 0.1, make_transform(translation=[0, 0, 0.05]))
        frame_cyl = env.render(cam)
    pts, _ = depth_to_world_points(frame.depth, intr, cam.T_world_cam)
    assert (frame.seg == sphere).sum() > 100
    dist = np.abs(np.linalg.norm(pts - [0, 0, 0.05], axis=1) - 0.05)
    assert dist.max() < 0.001
    pts, _ = depth_to_world_points(frame_cyl.depth, intr, cam.T_world_cam)
    assert (frame_cyl.seg == cyl).sum() > 100
    side = np.abs(pts[:, 2] - 0.05) < 0.045  # away from the flat caps
    assert np.abs(np.linalg.norm(pts[side, :2], axis=1) - 0.04).max() < 0.001


def test_off_centre_principal_point_is_rendered_exactly():
    with SimEnv(SimConfig(renderer="tiny")) as env:
        env.add_box(BOX_HALF, BOX_POSE)
        intr = Intrinsics(80, 64, 70.0, 66.0, 30.0, 40.0)
        cam = Camera(intr, look_at([0.5, 0.3, 0.4], [0.0, 0.0, 0.05]))
        frame = env.render(cam)
        assert ((frame.seg >= 0) != (ray_cast_box(cam) > 0)).sum() <= 2


def test_same_scene_renders_identical_bytes():
    def render_once():
        with SimEnv(SimConfig(renderer="tiny")) as env:
            env.add_plane()
            body = env.add_box(BOX_HALF, BOX_POSE, mass=0.3, rgba=(0.2, 0.5, 0.9, 1))
            env.step(100)
            f = env.render(Camera(Intrinsics.from_fov(64, 48, 60), look_at([0.4, 0.3, 0.5],
                                                                          [0, 0, 0])))
            return f.rgb.tobytes() + f.depth.tobytes() + f.seg.tobytes(), env.pose(body)

    (a, pose_a), (b, pose_b) = render_once(), render_once()
    assert a == b
    assert np.array_equal(pose_a, pose_b)


def test_box_settles_on_the_floor_at_its_half_height():
    with SimEnv() as env:
        env.add_plane(z=0.0)
        body = env.add_box([0.03, 0.04, 0.025], make_transform(translation=[0, 0, 0.2]), mass=0.2)
        steps = env.settle()
        assert steps is not None
        assert env.pose(body)[2, 3] == pytest.approx(0.025, abs=1e-3)


def test_each_env_owns_its_world():
    with SimEnv() as a, SimEnv() as b:
        assert a.client._client != b.client._client
        a.add_box([0.1, 0.1, 0.1])
        assert len(a.bodies()) == 1 and len(b.bodies()) == 0


def test_mesh_body_loads_and_rests_at_its_size(tmp_path):
    mesh = trimesh.creation.box(extents=[0.06, 0.04, 0.08])
    path = tmp_path / "box.obj"
    mesh.export(path)
    with SimEnv() as env:
        env.add_plane()
        body = env.add_mesh(str(path), [str(path)], make_transform(translation=[0, 0, 0.1]),
                            mass=0.1)
        assert env.settle() is not None
        assert env.pose(body)[2, 3] == pytest.approx(0.04, abs=2e-3)
        with pytest.raises(FileNotFoundError, match="mesh file not found"):
            env.add_mesh(str(tmp_path / "missing.obj"), [str(path)])


def test_bad_shapes_and_configs_are_clear_errors():
    with SimEnv() as env:
        with pytest.raises(ValueError, match="half extents"):
            env.add_box([0.1, -0.1, 0.1])
        with pytest.raises(ValueError, match="radius"):
            env.add_sphere(0.0)
    with pytest.raises(ConfigError, match="renderer"):
        SimConfig(renderer="vulkan")
    with pytest.raises(ConfigError, match="timestep"):
        SimConfig(timestep=0.0)


def _stack(env):
    env.add_plane()
    boxes = [env.add_box((0.03, 0.02, 0.01),
                         make_transform(translation=(0.01 * i, 0, 0.03 + 0.03 * i)), mass=0.2)
             for i in range(4)]
    gone = env.add_sphere(0.02, make_transform(translation=(0.3, 0, 0.1)), mass=0.1)
    env.remove(gone)
    env.set_rgba(boxes[0], (1, 0, 0, 1))
    return boxes


def _state(env, bodies):
    return b"".join(np.array([*env.client.getBasePositionAndOrientation(b)[0],
                              *env.client.getBaseVelocity(b)[0]]).tobytes() for b in bodies)


def test_snapshot_rebuilds_bodies_poses_and_velocities():
    with SimEnv() as env:
        boxes = _stack(env)
        env.step(60)  # mid-fall: velocities are non-zero
        snap = env.snapshot()
        expected = _state(env, boxes)
        with SimEnv.from_snapshot(snap) as again:
            assert again.bodies() == env.bodies()
            assert _state(again, boxes) == expected
            assert again.client.getVisualShapeData(boxes[0])[0][7] == (1.0, 0.0, 0.0, 1.0)


def test_rebuilt_worlds_step_alike_whatever_the_original_went_through():
    with SimEnv() as env:
        boxes = _stack(env)
        env.settle()
        snap, saved = env.snapshot(), env.client.saveState()
        # a history with new contacts, then back to the saved state in memory
        env.set_pose(boxes[3], make_transform(translation=(0.2, 0.0, 0.05)))
        env.step(200)
        env.client.restoreState(saved)
        runs = []
        for _ in range(2):
            with SimEnv.from_snapshot(snap) as world:
                world.set_pose(boxes[3], make_transform(translation=(0.0, 0.0, 0.2)))
                world.step(300)
                runs.append(_state(world, boxes))
        assert runs[0] == runs[1]


def _cube_urdf(tmp_path, half: float) -> str:
    """A URDF cube whose collision is a mesh (pybullet makes it a convex hull)."""
    path = tmp_path / "cube.obj"
    trimesh.creation.box(extents=[2 * half] * 3).export(path)
    urdf = tmp_path / "cube.urdf"
    urdf.write_text(f"""<robot name="cube"><link name="base">
  <inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
  </inertial>
  <collision><geometry><mesh filename="{path}"/></geometry></collision></link></robot>""")
    return str(urdf)


@pytest.mark.parametrize("gap", [0.005, 0.001, 0.0, -0.001])
def test_distance_is_the_true_gap_whatever_the_shapes(tmp_path, gap):
    half = 0.025
    obj = tmp_path / "cube.obj"
    trimesh.creation.box(extents=[2 * half] * 3).export(obj)
    with SimEnv() as env:
        at = [make_transform(translation=(x, 0.0, 0.5)) for x in (0.0, 2 * half + gap)]
        urdf = env.load_urdf(_cube_urdf(tmp_path, half), at[0])
        convex = env.add_mesh(str(obj), [str(obj)], at[1], mass=0.1)
        box = env.add_box([half] * 3, at[1] @ make_transform(translation=(0, 0.3, 0)))
        concave = env.add_mesh(str(obj), [str(obj)], at[1] @ make_transform(
            translation=(0, -0.3, 0)))
        shifted = env.load_urdf(_cube_urdf(tmp_path, half), make_transform(translation=(0.0, 0.3,
                                                                                       0.5)))
        other = env.load_urdf(_cube_urdf(tmp_path, half), make_transform(translation=(0.0, -0.3,
                                                                                     0.5)))
        assert env.margin(urdf) == env.margin(convex) == 0.001
        assert env.margin(box) == env.margin(concave) == 0.0
        for a, b, margins in ((urdf, convex, 0.002), (shifted, box, 0.001),
                              (other, concave, 0.001)):
            raw = min(p[8] for p in env.client.getClosestPoints(a, b, 0.05))
            assert raw == pytest.approx(gap - margins, abs=1e-4)  # pybullet's grown shapes
            assert env.distance(a, b, 0.05) == pytest.approx(gap, abs=1e-4)
            assert env.distance(b, a, 0.05) == pytest.approx(gap, abs=1e-4)
        assert env.distance(urdf, convex, gap - 1e-4) == float("inf")
        rebuilt = SimEnv.from_snapshot(env.snapshot())
        with rebuilt:
            assert rebuilt.distance(urdf, convex, 0.05) == pytest.approx(gap, abs=1e-4)
