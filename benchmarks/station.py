"""Speed of the station on this CPU, and pictures of it.

Prints:
  * build time of MakeStation (unveil scene, per seed), in s.
  * real-time factor of 6 s of the tool arm sweeping through the leaves of the vine
    (wall clock and process CPU time; goal: >= 2 on the 2-core machine), with the largest leaf
    deflection to show that the gripper did push the leaves.
  * render time per camera frame (colour alone; colour + depth + label), median in ms.
Writes:
  * OUT/station_views.png: the wrist camera's view of three scene seeds.
  * OUT/station_sweep.html: a self-contained Meshcat recording of the sweep.

Usage: .venv/bin/python benchmarks/station.py [--out out] [--seeds 0,1,2] [--frames 30]
       [--no-html]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from rgb2dmp.diagrams.station.control import PoseTrajectorySource, linear_pose_trajectory
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.station.station import InitializeStationContext, MakeStation

RTF_GOAL = 2.0
SWEEP_DURATION = 6.0


def sweep_trajectory(info):
    """Home -> one side of the view, across the leaves and back, in the task plane (6 s)."""
    x = float(info.task_plane_point_W[0])
    leaves = info.scene.leaves
    z = float(np.mean([leaf.hinge_W[2] - 0.6 * leaf.length for leaf in leaves]))
    return linear_pose_trajectory(
        info.X_WT_home,
        [[x, 0.3, z], [x, -0.3, z], [x, 0.3, z]],
        [1.0, 2.5, 2.5],
    )


def RunSweep(seed: int, meshcat: Meshcat | None = None):
    """Simulates the sweep; returns (wall s, cpu s, largest leaf angle rad, station)."""
    station = MakeStation(load_scenario("unveil", overrides=f"scene_seed: {seed}"), meshcat)
    info = station.info
    builder = DiagramBuilder()
    inner = builder.AddSystem(station.diagram)
    source = builder.AddSystem(PoseTrajectorySource(sweep_trajectory(info)))
    builder.Connect(source.get_output_port(), inner.GetInputPort("tool_arm.desired_pose"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    InitializeStationContext(info, context)
    plant_context = info.plant.GetMyContextFromRoot(context)
    joints = [
        info.plant.GetJointByName(leaf.joint_name, info.scene_instance)
        for leaf in info.scene.leaves
    ]
    simulator.Initialize()
    if meshcat is not None:
        meshcat.StartRecording()
    largest = 0.0
    wall = cpu = 0.0
    for k in range(1, 61):  # 0.1 s chunks, leaf angles read in between (outside the timing)
        w0, c0 = time.perf_counter(), time.process_time()
        simulator.AdvanceTo(k * SWEEP_DURATION / 60)
        wall += time.perf_counter() - w0
        cpu += time.process_time() - c0
        largest = max(largest, *(abs(j.get_angle(plant_context)) for j in joints))
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    return wall, cpu, largest, station


def RenderTimes(seed: int, frames: int) -> tuple[float, float]:
    """Median ms per frame: colour only; colour + depth + label. Each frame has a new state."""
    station = MakeStation(load_scenario("unveil", overrides=f"scene_seed: {seed}"))
    diagram, info = station.diagram, station.info
    context = station.CreateContext()
    plant_context = info.plant.GetMyMutableContextFromRoot(context)
    q0 = info.plant.GetPositions(plant_context, info.tool_arm)
    ports = [diagram.GetOutputPort(f"camera.{name}") for name in ("depth_image", "label_image")]
    rgb = diagram.GetOutputPort("camera.rgb_image")
    colour, full = [], []
    rgb.Eval(context)  # the first frame sets the renderer up
    for k in range(frames):
        info.plant.SetPositions(plant_context, info.tool_arm, q0 + 1e-4 * (k + 1))
        t0 = time.perf_counter()
        rgb.Eval(context)
        colour.append(time.perf_counter() - t0)
        info.plant.SetPositions(plant_context, info.tool_arm, q0 - 1e-4 * (k + 1))
        t0 = time.perf_counter()
        rgb.Eval(context)
        for port in ports:
            port.Eval(context)
        full.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(colour)), 1e3 * float(np.median(full))


def ViewsPng(seeds: list[int], path: Path) -> None:
    """The wrist camera's first frame for each seed, side by side, labelled."""
    tiles = []
    for seed in seeds:
        station = MakeStation(load_scenario("unveil", overrides=f"scene_seed: {seed}"))
        image = station.diagram.GetOutputPort("camera.rgb_image").Eval(station.CreateContext())
        tile = cv2.cvtColor(np.array(image.data[:, :, :3]), cv2.COLOR_RGB2BGR)
        cv2.putText(tile, f"seed {seed}", (12, 34), cv2.FONT_HERSHEY_SIMPLEX, 1.0, (0, 0, 0), 2)
        tiles.append(tile)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.hstack(tiles))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out"))
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--no-html", action="store_true")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]

    builds = []
    for seed in seeds:
        t0 = time.perf_counter()
        MakeStation(load_scenario("unveil", overrides=f"scene_seed: {seed}"))
        builds.append(time.perf_counter() - t0)
    print(
        f"build time (unveil, seeds {seeds}): {np.mean(builds):.2f} s mean, {max(builds):.2f} max"
    )

    wall, cpu, largest, _ = RunSweep(seeds[0])
    print(
        f"sweep through the leaves, {SWEEP_DURATION:.0f} s simulated: real-time factor "
        f"{SWEEP_DURATION / wall:.2f} (wall), {SWEEP_DURATION / cpu:.2f} (process CPU); "
        f"goal >= {RTF_GOAL}; largest leaf deflection {largest:.2f} rad"
    )

    colour_ms, full_ms = RenderTimes(seeds[0], args.frames)
    print(f"render per frame: colour {colour_ms:.1f} ms, colour + depth + label {full_ms:.1f} ms")

    views = args.out / "station_views.png"
    ViewsPng(seeds, views)
    print(f"wrote {views}")
    if not args.no_html:
        meshcat = Meshcat()
        wall_m, _, _, _ = RunSweep(seeds[0], meshcat)
        html = args.out / "station_sweep.html"
        html.write_text(meshcat.StaticHtml())
        print(
            f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB; the sweep with Meshcat "
            f"recording ran at real-time factor {SWEEP_DURATION / wall_m:.2f})"
        )


if __name__ == "__main__":
    main()
