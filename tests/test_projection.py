"""Algorithm 1 (system/projection.py) against Drake's own camera model."""

import numpy as np
import pytest
from pydrake.geometry import Box as BoxShape
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from rgb2dmp.system.pinhole import (
    intrinsics_from_camera_info,
    project_pixel_to_plane,
    project_pixel_to_plane_with_camera_info,
    project_world_to_pixel,
)
from rgb2dmp.system.projection import ImageToPlaneProjection

# DEVELOPERS.md: camera 0.68 m in front of the vine plane, optical axis along world +x, image x
# along world -y, image y along world -z.
R_WC_DEFAULT = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
X_WC_DEFAULT = RigidTransform(R_WC_DEFAULT, [-0.68, 0.0, 1.0])
PLANE_POINT = np.array([0.03, 0.0, 1.0])
PLANE_NORMAL = np.array([-1.0, 0.0, 0.0])

CAMERA_TILTS = [(0.0, 0.0, 0.0), (0.25, -0.3, 0.1), (-0.4, 0.2, 0.6)]  # roll, pitch, yaw (rad)
PLANE_TILTS = [(0.0, 0.0), (0.5, 0.0), (-0.3, 0.7)]  # about world y, then world z (rad)


def _tilted_camera(rpy) -> RigidTransform:
    """The default camera, rotated about its own axes by rpy and moved a little."""
    R = R_WC_DEFAULT @ RotationMatrix(RollPitchYaw(*rpy))
    return RigidTransform(R, X_WC_DEFAULT.translation() + 0.05 * np.array(rpy))


def _tilted_plane(tilt) -> tuple[np.ndarray, np.ndarray]:
    R = RotationMatrix.MakeZRotation(tilt[1]) @ RotationMatrix.MakeYRotation(tilt[0])
    return PLANE_POINT, R @ PLANE_NORMAL


def _make_sensor_diagram(X_WB, info, plane=None):
    """A SceneGraph with a VTK renderer and an RgbdSensor at X_WB (camera frame = body)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    if plane is not None:
        # A 2 cm thick slab whose front face (towards the camera) is the task plane.
        p0, n = plane
        R = RotationMatrix.MakeFromOneVector(n, 0)  # slab x-axis along the normal
        X_WS = RigidTransform(R, p0 - 0.01 * n)
        plant.RegisterVisualGeometry(
            plant.world_body(), X_WS, BoxShape(0.02, 3.0, 3.0), "plane", [0.6, 0.6, 0.6, 1.0]
        )
    plant.Finalize()
    core = RenderCameraCore("vtk", info, ClippingRange(0.01, 10.0), RigidTransform())
    sensor = builder.AddSystem(
        RgbdSensor(
            scene_graph.world_frame_id(),
            X_WB,
            ColorRenderCamera(core),
            DepthRenderCamera(core, DepthRange(0.02, 9.0)),
        )
    )
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return builder, sensor


def _sensor_pose_and_intrinsics(builder, sensor):
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    sensor_context = sensor.GetMyContextFromRoot(context)
    X_WB = sensor.body_pose_in_world_output_port().Eval(sensor_context)
    core = sensor.GetColorRenderCamera(sensor_context).core()
    X_WC = X_WB @ core.sensor_pose_in_camera_body()
    return diagram, sensor_context, X_WC, core.intrinsics()


def _points_on_plane_in_view(X_WC, info, p0, n, rng, count=25):
    """Random world points on the plane that the camera sees inside its image."""
    axis = X_WC.rotation().matrix()[:, 2]
    centre = X_WC.translation() + axis * ((p0 - X_WC.translation()) @ n) / (axis @ n)
    e1 = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    pts = centre + rng.uniform(-0.2, 0.2, (200, 1)) * e1 + rng.uniform(-0.2, 0.2, (200, 1)) * e2
    K = info.intrinsic_matrix()
    p_C = (pts - X_WC.translation()) @ X_WC.rotation().matrix()
    uvw = p_C @ K.T
    uv = uvw[:, :2] / uvw[:, 2:]
    inside = (
        (p_C[:, 2] > 0)
        & (uv[:, 0] >= 0)
        & (uv[:, 0] < info.width())
        & (uv[:, 1] >= 0)
        & (uv[:, 1] < info.height())
    )
    assert inside.sum() >= count
    return pts[inside][:count], uv[inside][:count]


@pytest.mark.parametrize("camera_tilt", CAMERA_TILTS)
@pytest.mark.parametrize("plane_tilt", PLANE_TILTS)
def test_algorithm_1_inverts_the_rgbd_sensor_camera_model_within_1e_9_m(camera_tilt, plane_tilt):
    info = CameraInfo(640, 480, 0.9)  # fov_y 0.9 rad
    builder, sensor = _make_sensor_diagram(_tilted_camera(camera_tilt), info)
    _, _, X_WC, intrinsics = _sensor_pose_and_intrinsics(builder, sensor)
    p0, n = _tilted_plane(plane_tilt)
    rng = np.random.default_rng(17)
    p_W, uv = _points_on_plane_in_view(X_WC, intrinsics, p0, n, rng)
    # uv came from CameraInfo.intrinsic_matrix() and the sensor's pose (Drake's model).
    np.testing.assert_allclose(
        project_world_to_pixel(p_W, *intrinsics_from_camera_info(intrinsics), X_WC), uv, atol=1e-9
    )
    back = project_pixel_to_plane_with_camera_info(uv, intrinsics, X_WC, p0, n)
    assert back.shape == p_W.shape
    np.testing.assert_allclose(back, p_W, atol=1e-9, rtol=0)
    # One pixel at a time gives the same, and a 4x4 pose the same as the RigidTransform.
    fx, fy, cx, cy = intrinsics_from_camera_info(intrinsics)
    one = project_pixel_to_plane(uv[3], fx, fy, cx, cy, X_WC.GetAsMatrix4(), p0, 7.0 * n)
    assert one.shape == (3,)
    np.testing.assert_allclose(one, p_W[3], atol=1e-9, rtol=0)


def test_algorithm_1_agrees_with_the_rendered_depth_of_a_tilted_plane():
    """The real renderer: the plane's depth at a pixel equals the z_C of Algorithm 1's point.

    Measured on Drake 1.51.1 / RenderEngineVtk: the pixel in row v, column u of a rendered image
    is centred at (u + 0.5, v + 0.5) in the intrinsics' coordinates (CameraInfo's docs place it at
    (u, v)); a 0.5 px error would show as ~0.2-0.8 mm of depth here.
    """
    info = CameraInfo(640, 480, 600.0, 620.0, 290.0, 260.0)
    X_WC = _tilted_camera((0.1, -0.15, 0.2))
    plane = _tilted_plane((0.4, 0.3))
    builder, sensor = _make_sensor_diagram(X_WC, info, plane)
    _, sensor_context, X_WC_sensor, _ = _sensor_pose_and_intrinsics(builder, sensor)
    depth = np.asarray(sensor.depth_image_32F_output_port().Eval(sensor_context).data)[:, :, 0]
    rng = np.random.default_rng(3)
    cols = rng.integers(0, 640, 30)
    rows = rng.integers(0, 480, 30)
    pixel_xy = np.column_stack([cols + 0.5, rows + 0.5])
    p_W = project_pixel_to_plane_with_camera_info(pixel_xy, info, X_WC_sensor, *plane)
    z_C = (p_W - X_WC_sensor.translation()) @ X_WC_sensor.rotation().matrix()[:, 2]
    np.testing.assert_allclose(depth[rows, cols], z_C, atol=1e-5, rtol=0)  # float32 depth
    shifted = project_pixel_to_plane_with_camera_info(pixel_xy - 0.5, info, X_WC_sensor, *plane)
    z_shifted = (shifted - X_WC_sensor.translation()) @ X_WC_sensor.rotation().matrix()[:, 2]
    assert np.abs(depth[rows, cols] - z_shifted).max() > 1e-4


def test_the_default_camera_sees_the_view_centre_at_the_principal_point():
    fx, fy, cx, cy = 600.0, 600.0, 320.0, 240.0
    p = project_pixel_to_plane([cx, cy], fx, fy, cx, cy, X_WC_DEFAULT, PLANE_POINT, PLANE_NORMAL)
    np.testing.assert_allclose(p, [0.03, 0.0, 1.0], atol=1e-15)
    # Image x to the right is world -y, image y down is world -z (DEVELOPERS.md).
    right = project_pixel_to_plane(
        [cx + 100, cy], fx, fy, cx, cy, X_WC_DEFAULT, PLANE_POINT, PLANE_NORMAL
    )
    down = project_pixel_to_plane(
        [cx, cy + 100], fx, fy, cx, cy, X_WC_DEFAULT, PLANE_POINT, PLANE_NORMAL
    )
    np.testing.assert_allclose(right, [0.03, -0.71 / 6, 1.0], atol=1e-12)
    np.testing.assert_allclose(down, [0.03, 0.0, 1.0 - 0.71 / 6], atol=1e-12)


# --- errors ----------------------------------------------------------------------------------

INTR = (600.0, 600.0, 320.0, 240.0)


def test_a_ray_parallel_to_the_plane_is_an_error():
    # The optical axis is world +x; a plane whose normal is world z contains that direction.
    with pytest.raises(ValueError, match="parallel"):
        project_pixel_to_plane([320.0, 240.0], *INTR, X_WC_DEFAULT, [0.0, 0.0, 1.2], [0, 0, 1])
    # Vectorised: one bad pixel among good ones is reported.
    pixels = np.array([[320.0, 100.0], [320.0, 240.0]])
    with pytest.raises(ValueError, match="parallel"):
        project_pixel_to_plane(pixels, *INTR, X_WC_DEFAULT, [0.0, 0.0, 1.2], [0, 0, 1])


def test_a_plane_behind_the_camera_is_an_error():
    with pytest.raises(ValueError, match="behind the camera"):
        project_pixel_to_plane([300.0, 200.0], *INTR, X_WC_DEFAULT, [-1.0, 0.0, 1.0], [1, 0, 0])
    # Through the camera centre: the ray meets it at the camera, not in front.
    with pytest.raises(ValueError, match="behind the camera"):
        project_pixel_to_plane([300.0, 200.0], *INTR, X_WC_DEFAULT, [-0.68, 0.0, 5.0], [1, 0, 0])
    # A pixel whose ray leaves the plane behind (the plane is tilted away above the horizon).
    tilted = RotationMatrix.MakeYRotation(1.25) @ PLANE_NORMAL
    with pytest.raises(ValueError, match="behind the camera"):
        project_pixel_to_plane([320.0, 0.0], *INTR, X_WC_DEFAULT, PLANE_POINT, tilted)


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"pixel_xy": [1.0, 2.0, 3.0]}, "pixel_xy"),
        ({"pixel_xy": [np.nan, 2.0]}, "pixel_xy"),
        ({"fx": 0.0}, "fx"),
        ({"fy": -5.0}, "fy"),
        ({"cx": np.inf}, "cx"),
        ({"cy": "a"}, "cy"),
        ({"X_WC": np.eye(3)}, "X_WC"),
        ({"X_WC": np.diag([1.0, 1.0, -1.0, 1.0])}, "X_WC"),
        ({"X_WC": 2.0 * np.eye(4)}, "X_WC"),
        ({"plane_point_W": [0.0, 1.0]}, "plane_point_W"),
        ({"plane_normal_W": [0.0, 0.0, 0.0]}, "plane_normal_W"),
        ({"plane_normal_W": [np.nan, 0.0, 1.0]}, "plane_normal_W"),
    ],
)
def test_bad_arguments_are_value_errors_naming_them(kwargs, name):
    args = {
        "pixel_xy": [320.0, 240.0],
        "fx": 600.0,
        "fy": 600.0,
        "cx": 320.0,
        "cy": 240.0,
        "X_WC": X_WC_DEFAULT,
        "plane_point_W": PLANE_POINT,
        "plane_normal_W": PLANE_NORMAL,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        project_pixel_to_plane(**args)


def test_camera_info_helper_rejects_other_objects():
    with pytest.raises(ValueError, match="camera_info"):
        intrinsics_from_camera_info((600.0, 600.0, 320.0, 240.0))
    info = CameraInfo(640, 480, 500.0, 510.0, 300.0, 200.0)
    assert intrinsics_from_camera_info(info) == (500.0, 510.0, 300.0, 200.0)


# --- the LeafSystem --------------------------------------------------------------------------


def test_system_with_an_input_pose_equals_the_function():
    info = CameraInfo(640, 480, 0.9)
    X_WC = _tilted_camera((0.2, 0.1, -0.3))
    p0, n = _tilted_plane((0.3, -0.2))
    system = ImageToPlaneProjection.FromCameraInfo(info, p0, n)
    assert system.num_input_ports() == 2
    context = system.CreateDefaultContext()
    system.GetInputPort("pixel_xy").FixValue(context, [100.0, 400.0])
    system.GetInputPort("X_WC").FixValue(context, X_WC)
    expected = project_pixel_to_plane_with_camera_info([100.0, 400.0], info, X_WC, p0, n)
    np.testing.assert_allclose(
        system.GetOutputPort("p_W").Eval(context), expected, atol=1e-15, rtol=0
    )
    # Errors at evaluation time come out as ValueError.
    system.GetInputPort("X_WC").FixValue(context, RigidTransform([5.0, 0.0, 1.0]) @ X_WC)
    with pytest.raises(ValueError, match="behind the camera"):
        system.GetOutputPort("p_W").Eval(context)


def test_system_with_a_fixed_pose_has_only_the_pixel_input():
    system = ImageToPlaneProjection(*INTR, PLANE_POINT, PLANE_NORMAL, X_WC=X_WC_DEFAULT)
    assert system.num_input_ports() == 1
    assert not system.HasInputPort("X_WC")
    context = system.CreateDefaultContext()
    system.GetInputPort("pixel_xy").FixValue(context, [320.0, 240.0])
    np.testing.assert_allclose(system.GetOutputPort("p_W").Eval(context), [0.03, 0.0, 1.0])
    assert system.HasDirectFeedthrough(0, 0)


def test_system_constructor_rejects_bad_arguments():
    with pytest.raises(ValueError, match="fx"):
        ImageToPlaneProjection(0.0, 600.0, 320.0, 240.0, PLANE_POINT, PLANE_NORMAL)
    with pytest.raises(ValueError, match="plane_normal_W"):
        ImageToPlaneProjection(*INTR, PLANE_POINT, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="X_WC"):
        ImageToPlaneProjection(*INTR, PLANE_POINT, PLANE_NORMAL, X_WC=np.ones((4, 4)))


def test_system_fed_by_the_rgbd_sensor_pose_in_a_simulated_diagram():
    info = CameraInfo(640, 480, 0.9)
    X_WB = _tilted_camera((0.1, 0.2, 0.0))
    p0, n = _tilted_plane((0.2, 0.4))
    builder, sensor = _make_sensor_diagram(X_WB, info)
    proj = builder.AddSystem(ImageToPlaneProjection.FromCameraInfo(info, p0, n))
    pixel = builder.AddSystem(ConstantVectorSource([250.0, 300.0]))
    builder.Connect(pixel.get_output_port(), proj.GetInputPort("pixel_xy"))
    builder.Connect(sensor.body_pose_in_world_output_port(), proj.GetInputPort("X_WC"))
    log = builder.AddSystem(VectorLogSink(3, publish_period=0.01))
    builder.Connect(proj.GetOutputPort("p_W"), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.05)
    data = log.FindLog(simulator.get_context()).data()
    expected = project_pixel_to_plane_with_camera_info([250.0, 300.0], info, X_WB, p0, n)
    np.testing.assert_allclose(data, np.repeat(expected[:, None], data.shape[1], 1), atol=1e-12)
