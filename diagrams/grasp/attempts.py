"""One grasp episode of a built grasp diagram (`RunGrasp`): up to `GraspOptions.max_attempts`
attempts, each perceived from its latched image, executed and judged by the robot from its
finger opening and, after a hold with another attempt left, its look
(`rgb2dmp.diagrams.grasp.look`); between attempts the motion retracts (an `AttemptStart` with a
`Retract`).

The robot's side reads a `RobotView`; the ground truth (`rgb2dmp.diagrams.grasp.judge.
GraspJudge`) decides the success: the target between the fingers (touched by both), at least
`success_height` above the table and, for a kind with an up axis, within `UPRIGHT_DEG` of
upright, checked every HOLD_CHECK_PERIOD through the hold.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.systems.framework import Context

from rgb2dmp.diagrams.episodes.policy_wiring import (
    StartEpisode,
    WriteEpisodeRecording,
    project_pixel_path,
    rgb_array,
)
from rgb2dmp.diagrams.episodes.timing import EpisodeTiming
from rgb2dmp.diagrams.grasp.diagram import N_DOFS, GraspDiagram
from rgb2dmp.diagrams.grasp.judge import DROPPED, TOPPLED_IN_HAND, GraspJudge
from rgb2dmp.diagrams.grasp.look import Look, TargetFinder
from rgb2dmp.diagrams.grasp.motion import AttemptStart
from rgb2dmp.diagrams.grasp.options import Retract
from rgb2dmp.diagrams.grasp.results import GraspAttempt, GraspResult
from rgb2dmp.diagrams.grasp.robot_view import RobotView
from rgb2dmp.system.dmp_path import kernel_matrix

__all__ = ["HOLD_CHECK_PERIOD", "RunGrasp"]

HOLD_CHECK_PERIOD = 0.05
"""The judge checks the hold this often (s), from the lift's end to the hold's end."""


def RunGrasp(
    grasp: GraspDiagram,
    *,
    configure: Callable[[Context], None] | None = None,
    replan: Callable[[Context], None] | None = None,
    find_target: TargetFinder | None = None,
    record_html: str | Path | None = None,
) -> GraspResult:
    """Simulates one grasp episode of a built grasp diagram in a fresh context.

    Args:
        grasp: the diagram (reusable: every call starts from its default context).
        configure: called with the fresh root context before the simulation starts (e.g. to
            set a fixed-weights policy's weights).
        replan: called with the root context before a second attempt's perception, after its
            new image is latched (a ground-truth policy replans on the changed scene there; a
            network predicts from the new image without it).
        find_target: the look's target finder; None: no look (the finger opening alone
            judges the grasp).
        record_html: write the Meshcat recording to this HTML file; needs a Meshcat.

    Returns:
        The GraspResult.

    Raises:
        ValueError: `record_html` without a Meshcat; non-finite weights.
    """
    options = grasp.options
    timing = EpisodeTiming()
    start = time.perf_counter()
    context, simulator = StartEpisode(grasp, configure, record_html, "MakeGraspDiagram")
    judge, view = GraspJudge(grasp.station.info), RobotView(grasp)
    motion_context = grasp.motion.GetMyMutableContextFromRoot(context)

    attempts: list[GraspAttempt] = []
    t0 = options.capture_time
    t_sim = time.perf_counter()
    simulator.AdvanceTo(t0 + grasp.station.info.plant.time_step())  # the latch samples the image
    timing.capture = time.perf_counter() - t_sim
    failure = "empty grasp"
    for number in range(1, options.max_attempts + 1):
        if number > 1:
            _Relatch(grasp, context, replan)
        weights = _Weights(grasp, context, timing)
        if weights is None:
            failure = "target not found"
            break
        captured = _Captured(grasp, judge, context, weights)
        simulator.AdvanceTo(options.judge_time(t0))
        width = view.FingerWidth(context)
        record = GraspAttempt(
            t0=t0,
            width_closed=width,
            held=width >= options.empty_width,
            success=False,
            slip=None,
            **captured,
        )
        attempts.append(record)
        last = number == options.max_attempts
        if record.held:
            failure = _Hold(judge, simulator, context, record, options)
            if last or find_target is None or options.look_shift == 0:
                break
            verdict = Look(grasp, view, simulator, context, find_target, t0, timing)
            record.followed, record.seen_held = verdict.followed, verdict.seen_held
            record.set_aside = verdict.aside_xy
            if verdict.seen_held is not False:
                break
            retracting = AttemptStart(t0, Retract.LOOK, verdict.aside_xy)
        else:
            failure = judge.Failure(context) or "empty grasp"
            if failure != "empty grasp" or last:
                break
            retracting = AttemptStart(t0, Retract.EMPTY)
        grasp.motion.SetAttempt(motion_context, retracting)
        t0 = options.retreat_end(t0, retracting.retract)
        simulator.AdvanceTo(t0)
        grasp.motion.SetAttempt(motion_context, AttemptStart(t0))
        if retracting.retract is Retract.LOOK and judge.Failure(context):
            failure = judge.Failure(context)
            break
    timing.simulation = time.perf_counter() - t_sim - timing.perception - timing.capture

    t_render = time.perf_counter()
    image_after = rgb_array(grasp.diagram.GetOutputPort("camera.rgb_image").Eval(context))
    timing.rendering = time.perf_counter() - t_render
    written = WriteEpisodeRecording(grasp.meshcat, record_html)
    timing.total = time.perf_counter() - start
    timing.simulated = context.get_time()
    success = failure is None
    return GraspResult(
        success=success,
        success_attempt=len(attempts) if success else None,
        failure=failure,
        attempts=attempts,
        target_height=judge.Height(context),
        image_after=image_after,
        timing=timing,
        record_html=written,
    )


def _Relatch(grasp: GraspDiagram, context: Context, replan) -> None:
    """Latches the camera's current image (and oracle mask) for the next attempt, then calls
    `replan` with the root context."""
    for hold in grasp.latches:
        hold_context = hold.GetMyMutableContextFromRoot(context)
        hold_context.SetAbstractState(0, hold.get_input_port().Eval(hold_context))
    if replan is not None:
        replan(context)


def _Weights(grasp: GraspDiagram, context: Context, timing: EpisodeTiming) -> np.ndarray | None:
    """The policy's weights W, shape (3, K), of the latched image, or None when its
    "target_found" output says no target (its time is added to `timing.perception`).

    Raises:
        ValueError: non-finite weights.
    """
    t_percept = time.perf_counter()
    weights = np.array(grasp.diagram.GetOutputPort("policy.weights").Eval(context), dtype=float)
    policy = grasp.policy
    found = not policy.HasOutputPort("target_found") or bool(
        policy.GetOutputPort("target_found").Eval(policy.GetMyContextFromRoot(context))[0] > 0.5
    )
    timing.perception += time.perf_counter() - t_percept
    if not found:
        return None
    weights = weights.reshape(N_DOFS, grasp.n_kernels)
    if not np.all(np.isfinite(weights)):
        raise ValueError(f"policy {policy.get_name()!r} output non-finite weights")
    return weights


def _Captured(grasp: GraspDiagram, judge: GraspJudge, context: Context, weights) -> dict:
    """The GraspAttempt fields of an attempt's capture: the weights, the latched image, the
    target's mask (GraspOptions.record_target_mask; else None) and the path of `weights`
    (path_px: pixels and image yaw, shape (N, 3); path_W: on the table top, m, world, (N, 3))."""
    diagram, info = grasp.diagram, grasp.station.info
    X_WC = diagram.GetOutputPort("camera.X_WC_captured").Eval(context)
    width, height = grasp.image_size_wh
    s = np.linspace(0.0, 1.0, grasp.options.n_path_samples)
    path = (weights @ kernel_matrix(s, grasp.n_kernels)).T * np.array([width, height, 2 * np.pi])
    plane = (info.scene.task_plane_point_W, info.scene.task_plane_normal_W)
    label = diagram.GetOutputPort("camera.label_image")
    return {
        "weights": weights,
        "path_px": path,
        "path_W": project_pixel_path(path[:, :2], info.camera_info, X_WC, *plane),
        "image": rgb_array(diagram.GetOutputPort("camera.rgb_image_captured").Eval(context)),
        "target_mask": judge.mask(label.Eval(context))
        if grasp.options.record_target_mask
        else None,
    }


def _Hold(
    judge: GraspJudge, simulator, context: Context, record: GraspAttempt, options
) -> str | None:
    """Lifts and holds a held attempt (until `end_time`), checking the hold every
    HOLD_CHECK_PERIOD (`GraspJudge.HoldFault`); sets its slip and ground-truth success, and
    returns the episode's failure so far (None on success): TOPPLED_IN_HAND, else what the
    target's pose shows at the end (`GraspJudge.Failure`), else DROPPED."""
    p_before = judge.InTool(context)
    t, end = options.hold_start(record.t0), options.end_time(record.t0)
    simulator.AdvanceTo(t)
    fault = judge.HoldFault(context, options.success_height)
    while fault is None and t < end:
        t = min(t + HOLD_CHECK_PERIOD, end)
        simulator.AdvanceTo(t)
        fault = judge.HoldFault(context, options.success_height)
    simulator.AdvanceTo(end)
    record.slip = float(np.linalg.norm(judge.InTool(context) - p_before))
    record.success = fault is None
    if fault is None or fault == TOPPLED_IN_HAND:
        return fault
    return judge.Failure(context) or DROPPED
