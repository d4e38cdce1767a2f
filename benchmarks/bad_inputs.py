"""Probe: feeds the project bad input, as a careful user or an attacker would, and counts the
outcomes per area.

Each case runs on copies in a temporary folder (nothing of the checkout or the data is
changed) and ends in one of:
    refused    the command exits non-zero with one error line (argparse's usage line allowed),
               or the API raises InputError / ValueError, or the server answers 4xx;
    done right the input is handled correctly (e.g. a copy that keeps every part);
    traceback  a Python traceback reaches the user (or the server answers 5xx);
    silent     the bad input is accepted (exit 0, a 2xx answer, no exception);
    lost       data was lost or garbled, or a refused command left debris behind;
    hang       the command ran past its time limit.

    python benchmarks/bad_inputs.py [--data ../shared/datasets/unveil_real] [--only AREA]
        [--json]

Cases that need the real demo set are skipped (and said) when it is absent. Prints one line a
case and a table of counts per area.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from safetensors.numpy import load_file, save_file

from rgb2dmp.system import dmp
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.projection import ImageToPlaneProjection

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINTS = ROOT / "learned" / "checkpoints"
OUTCOMES = ("refused", "done right", "traceback", "silent", "lost", "hang")


@dataclass
class Run:
    """One finished command."""

    rc: int | None
    out: str
    err: str
    timed_out: bool


def _cli_module() -> str:
    """The console command's module (`pyproject.toml`'s [project.scripts])."""
    text = (ROOT / "pyproject.toml").read_text()
    match = re.search(r'^rgb2dmp = "([\w.]+):main"', text, re.MULTILINE)
    return match.group(1)


def cli(args: list[str], timeout: float = 120.0, interrupt_after: float | None = None) -> Run:
    """Runs `rgb2dmp ARGS` in a new process; with interrupt_after, sends SIGINT after that
    many seconds."""
    command = [
        sys.executable,
        "-c",
        f"import sys; from {_cli_module()} import main; sys.exit(main())",
    ]
    process = subprocess.Popen(
        command + args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        preexec_fn=_default_sigint,
    )
    try:
        if interrupt_after is not None:
            try:
                out, err = process.communicate(timeout=interrupt_after)
                return Run(process.returncode, out, err, False)
            except subprocess.TimeoutExpired:
                process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=timeout)
        return Run(process.returncode, out, err, False)
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
        return Run(None, out, err, True)


def _default_sigint() -> None:
    """Ctrl-C's default in the child: a shell starts background jobs with SIGINT ignored, and
    a child would inherit that, so Python would install no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def judge(run: Run, lost: bool = False, done_right: bool = False) -> tuple[str, str]:
    """(outcome, the line that tells) of a command run."""
    text = run.out + run.err
    if run.timed_out:
        return "hang", "killed at the time limit"
    if "Traceback (most recent call last)" in text:
        return "traceback", _last_line(text)
    if lost:
        return "lost", _last_line(text) or "data changed or debris left"
    if run.rc == 0:
        return ("done right" if done_right else "silent"), _last_line(run.out) or "exit 0"
    lines = [line for line in run.err.splitlines() if line.strip()]
    errors = [line for line in lines if "error" in line.lower()]
    if len(errors) == 1:
        return "refused", errors[0]
    return "traceback", f"exit {run.rc}, {len(lines)} lines on stderr"


def _last_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    return lines[-1][:160] if lines else ""


def _raises(call: Callable[[], object]) -> tuple[str, str]:
    """Outcome of an API call that must refuse its input."""
    try:
        result = call()
    except (InputError, ValueError) as error:
        text = str(error)
        return (
            ("refused", text.splitlines()[0][:160])
            if "\n" not in text.strip()
            else (
                "traceback",
                "a multi-line message",
            )
        )
    except Exception as error:  # noqa: BLE001 - any other exception is what we count
        return "traceback", f"{type(error).__name__}: {error}"[:160]
    return "silent", f"returned {str(result)[:100]}"


# ---------------------------------------------------------------------------------------------
# Fixtures: copies in a temporary folder.


class Fixtures:
    """Lazily made copies of data and checkpoints under one temporary folder."""

    def __init__(self, tmp: Path, real: Path | None):
        self.tmp = tmp
        self.real = real
        self._made: dict[str, Path] = {}

    def fresh(self, name: str) -> Path:
        """A path under the temporary folder that does not exist yet."""
        path = self.tmp / name
        k = 0
        while path.exists():
            k += 1
            path = self.tmp / f"{name}_{k}"
        return path

    def real_copy(self, n_train: int = 4, n_dev: int = 2) -> Path:
        """A small copy of the real set (train and dev samples)."""
        out = self.fresh("real")
        for split, n in (("train", n_train), ("dev", n_dev)):
            for sample in sorted((self.real / split).iterdir())[:n]:
                shutil.copytree(sample, out / split / sample.name)
        return out

    def checkpoint(self, name: str) -> Path:
        """A copy of a shipped checkpoint."""
        out = self.fresh(name)
        shutil.copytree(CHECKPOINTS / name, out)
        return out

    def bit_rot(self, name: str) -> Path:
        """A copy of a shipped checkpoint with one weight changed (finite: doubled plus 0.5)."""
        out = self.checkpoint(name)
        weights = out / "model.safetensors"
        tensors = load_file(str(weights))
        key = sorted(k for k, v in tensors.items() if v.dtype.kind == "f" and v.size > 1)[0]
        tensors[key] = tensors[key].copy()
        tensors[key].flat[0] = tensors[key].flat[0] * 2 + 0.5
        save_file(tensors, str(weights))
        return out


def _edit_demo(sample: Path, edit: Callable[[dict], None]) -> None:
    path = sample / "demo.json"
    demo = json.loads(path.read_text())
    edit(demo)
    path.write_text(json.dumps(demo))


def _first(folder: Path, split: str = "train") -> Path:
    return sorted((folder / split).iterdir())[0]


def _tree(path: Path) -> list[tuple[str, int]]:
    """What a folder holds (relative names and sizes), to tell whether a run changed it."""
    if not path.exists():
        return []
    return sorted(
        (str(p.relative_to(path)), p.stat().st_size if p.is_file() else -1) for p in path.rglob("*")
    )


# ---------------------------------------------------------------------------------------------
# Cases: (area, name, function of the fixtures -> (outcome, line)).


def _data_zero_length_path(fx: Fixtures):
    data = fx.real_copy()
    _edit_demo(
        _first(data),
        lambda d: d.__setitem__("trajectory_px_xy", [[320.0, 240.0]] * len(d["trajectory_px_xy"])),
    )
    ckpt = CHECKPOINTS / "unveil_real_resnet18"
    return judge(
        cli(["evaluate", "--checkpoint", str(ckpt), "--data", str(data), "--splits", "train"])
    )


def _scaled_weights(fx: Fixtures) -> Path:
    data = fx.real_copy()

    def edit(d):
        d["mp"]["weights_normalized_xy"] = (
            np.asarray(d["mp"]["weights_normalized_xy"]) * 1000.0
        ).tolist()

    _edit_demo(_first(data), edit)
    return data


def _data_weights_not_fitting_evaluate(fx: Fixtures):
    data = _scaled_weights(fx)
    ckpt = CHECKPOINTS / "unveil_real_resnet18"
    return judge(
        cli(["evaluate", "--checkpoint", str(ckpt), "--data", str(data), "--splits", "train"])
    )


def _data_weights_not_fitting_show(fx: Fixtures):
    data = _scaled_weights(fx)
    out = fx.fresh("sheet").with_suffix(".png")
    return judge(cli(["show-dataset", str(data), "--out", str(out), "--split", "train"]))


def _ckpt_bit_rot_evaluate(fx: Fixtures):
    data = fx.real_copy()
    ckpt = fx.bit_rot("unveil_real_resnet18")
    return judge(
        cli(["evaluate", "--checkpoint", str(ckpt), "--data", str(data), "--splits", "train"])
    )


def _ckpt_bit_rot_copy(fx: Fixtures):
    ckpt = fx.bit_rot("unveil_real_resnet18")
    out = fx.fresh("copy")
    run = cli(["copy-checkpoint", str(ckpt), str(out)])
    return judge(run, lost=run.rc != 0 and out.exists())


def _train_argv(data: Path, out: Path, *extra: str) -> list[str]:
    """`rgb2dmp train` of a small Resnet-DMP (64 px, one epoch unless `extra` says more)."""
    return ["train", "--model", "resnet18_dmp", "--data", str(data), "--out", str(out),
            "--epochs", "1", "--input-size", "64", "--no-progress", *extra]  # fmt: skip


def _train_case(fx: Fixtures, *extra: str, data: Path | None = None):
    """A training on a copy of the real set with `extra` options; lost if a refused run left
    its --out folder."""
    data = fx.real_copy() if data is None else data
    out = fx.fresh("train")
    run = cli(_train_argv(data, out, *extra), timeout=300)
    return judge(run, lost=run.rc != 0 and out.exists())


def _ckpt_bit_rot_init_from(fx: Fixtures):
    return _train_case(fx, "--init-from", str(fx.bit_rot("unveil_real_resnet18")))


def _ckpt_copy_keeps_segmenter(fx: Fixtures):
    out = fx.fresh("grasp_copy")
    run = cli(["copy-checkpoint", str(CHECKPOINTS / "grasp_sim_resnet18"), str(out)])
    complete = (out / "segmenter").is_dir() and any((out / "segmenter").iterdir())
    if run.rc == 0 and not complete:
        return "lost", "the copy has no segmenter/"
    return judge(run, done_right=complete)


def _ckpt_grasp_to_unveil(fx: Fixtures):
    return judge(
        cli(
            [
                "episodes",
                "--task",
                "unveil",
                "--policy",
                str(CHECKPOINTS / "grasp_sim_resnet18"),
                "--seeds",
                "8000:8001",
            ]
        )
    )


def _seeds_training_scenes(fx: Fixtures):
    return judge(
        cli(
            [
                "episodes",
                "--task",
                "unveil",
                "--policy",
                str(CHECKPOINTS / "unveil_sim_resnet18"),
                "--seeds",
                "1000:1001",
            ]
        )
    )


def _seeds_demos_on_table(fx: Fixtures):
    out = fx.fresh("demos")
    run = cli(
        ["generate-demos", "--n", "1", "--seed", "5000", "--out", str(out), "--split", "1,0,0"]
    )
    return judge(run, lost=run.rc != 0 and out.exists())


def _seeds_demos_into_real(fx: Fixtures):
    data = fx.real_copy()
    before = _tree(data)
    run = cli(
        ["generate-demos", "--n", "1", "--seed", "1000", "--out", str(data), "--split", "1,0,0"]
    )
    return judge(run, lost=run.rc != 0 and _tree(data) != before)


def _train_average_beyond_epochs(fx: Fixtures):
    return _train_case(fx, "--average-from", "5")


def _lost_train_lr_inf(fx: Fixtures):
    return _train_case(fx, "--lr", "inf")


def _lost_generation_seed(fx: Fixtures):
    out = fx.fresh("demos")
    first = cli(
        ["generate-demos", "--n", "1", "--seed", "1000", "--out", str(out), "--split", "1,0,0"],
        timeout=400,
    )
    if first.rc != 0:
        return "traceback", f"the first generation failed: {_last_line(first.err)}"
    record = (out / "generation.json").read_text()
    run = cli(
        ["generate-demos", "--n", "1", "--seed", "1010", "--out", str(out), "--split", "1,0,0"],
        timeout=400,
    )
    return judge(run, lost=(out / "generation.json").read_text() != record)


def _debris(fx: Fixtures, args: Callable[[Path], list[str]]):
    out = fx.fresh("out")
    run = cli(args(out))
    return judge(run, lost=run.rc != 0 and out.exists())


def _lost_episodes_out(fx: Fixtures):
    return _debris(
        fx,
        lambda out: [
            "episodes",
            "--task",
            "unveil",
            "--policy",
            "no-such-policy",
            "--seeds",
            "8000:8001",
            "--out",
            str(out),
        ],
    )


def _lost_vary_out(fx: Fixtures):
    data = fx.real_copy()
    return _debris(
        fx,
        lambda out: [
            "vary-grasp-demos",
            "--data",
            str(data),
            "--out",
            str(out),
            "--seed",
            "0",
            "--min",
            "5",
            "--max",
            "1",
        ],
    )


def _lost_segmenter_out(fx: Fixtures):
    return _debris(
        fx,
        lambda out: [
            "train-segmenter",
            "--data",
            str(fx.fresh("none")),
            "--out",
            str(out),
            "--epochs",
            "1",
        ],
    )


def _lost_side_out(fx: Fixtures):
    data = fx.real_copy()
    return _debris(
        fx,
        lambda out: [
            "train-side",
            "--paths",
            str(fx.fresh("none")),
            "--data",
            str(data),
            "--out",
            str(out),
            "--epochs",
            "1",
        ],
    )


def _hang_ray_port(fx: Fixtures):
    return judge(
        cli(
            [
                "episodes",
                "--task",
                "unveil",
                "--policy",
                "demonstrator-camera",
                "--seeds",
                "8000:8001",
                "--ray",
                "127.0.0.1:1",
            ],
            timeout=120,
        )
    )


def _file_as_out(fx: Fixtures, args: Callable[[Path], list[str]]):
    file = fx.fresh("a_file")
    file.write_text("keep me\n")
    run = cli(args(file))
    return judge(run, lost=file.read_text() != "keep me\n")


def _tb_train_out_file(fx: Fixtures):
    data = fx.real_copy()
    return _file_as_out(
        fx,
        lambda f: [
            "train",
            "--model",
            "resnet18_dmp",
            "--data",
            str(data),
            "--out",
            str(f),
            "--epochs",
            "1",
            "--input-size",
            "64",
        ],
    )


def _tb_demos_out_file(fx: Fixtures):
    return _file_as_out(
        fx,
        lambda f: [
            "generate-demos",
            "--n",
            "1",
            "--seed",
            "1000",
            "--out",
            str(f),
            "--split",
            "1,0,0",
        ],
    )


def _tb_overlays_file(fx: Fixtures):
    data = fx.real_copy()
    ckpt = CHECKPOINTS / "unveil_real_resnet18"
    return _file_as_out(
        fx,
        lambda f: [
            "evaluate",
            "--checkpoint",
            str(ckpt),
            "--data",
            str(data),
            "--splits",
            "train",
            "--overlays",
            str(f),
        ],
    )


def _evaluate_option(option: str, value: str):
    def case(fx: Fixtures):
        data = fx.real_copy()
        ckpt = CHECKPOINTS / "unveil_real_resnet18"
        return judge(
            cli(
                [
                    "evaluate",
                    "--checkpoint",
                    str(ckpt),
                    "--data",
                    str(data),
                    "--splits",
                    "train",
                    option,
                    value,
                ]
            )
        )

    return case


def _train_option(option: str, value: str):
    def case(fx: Fixtures):
        return _train_case(fx, option, value)

    return case


def _ray_address(address: str):
    def case(fx: Fixtures):
        return judge(
            cli(
                [
                    "episodes",
                    "--task",
                    "unveil",
                    "--policy",
                    "demonstrator-camera",
                    "--seeds",
                    "8000:8001",
                    "--ray",
                    address,
                ],
                timeout=120,
            )
        )

    return case


def _tb_vary_without_scene_seed(fx: Fixtures):
    data = fx.real_copy()
    out = fx.fresh("variants")
    run = cli(["vary-grasp-demos", "--data", str(data), "--out", str(out), "--seed", "0"])
    return judge(run, lost=run.rc != 0 and out.exists())


def _tb_train_ctrl_c(fx: Fixtures):
    data = fx.real_copy(n_train=8, n_dev=2)
    out = fx.fresh("train")
    run = cli(
        [
            "train",
            "--model",
            "resnet18_dmp",
            "--data",
            str(data),
            "--out",
            str(out),
            "--epochs",
            "50",
            "--input-size",
            "64",
            "--no-progress",
        ],
        timeout=120,
        interrupt_after=40,
    )
    if run.timed_out:
        return "hang", "still running 120 s after Ctrl-C"
    if run.rc == 0:
        return "silent", "finished before the interrupt (raise interrupt_after's time)"
    text = run.out + run.err
    if "Traceback" in text:
        return "traceback", _last_line(text)
    resumed = cli(
        [
            "train",
            "--model",
            "resnet18_dmp",
            "--data",
            str(data),
            "--out",
            str(out),
            "--epochs",
            "1",
            "--input-size",
            "64",
            "--no-progress",
        ],
        timeout=300,
    )
    if run.rc == 130 and len([x for x in run.err.splitlines() if x.strip()]) <= 1:
        return (
            "done right" if resumed.rc in (0, 2) and "Traceback" not in resumed.err else "lost"
        ), _last_line(run.err)
    return "traceback", f"exit {run.rc}: {_last_line(run.err)}"


def _tb_dmp_demo_kernels(fx: Fixtures):
    return judge(
        cli(
            ["dmp-demo", "--n-kernels", "100000", "--out", str(fx.fresh("d").with_suffix(".png"))],
            timeout=120,
        )
    )


def _api_phases_outside(fx: Fixtures):
    y = np.stack([np.linspace(0, 1, 50), np.linspace(0, 2, 50)])
    return _raises(lambda: dmp.fit_weights(y, 10, s=np.linspace(-1, 2, 50)))


def _api_phases_equal(fx: Fixtures):
    y = np.stack([np.linspace(0, 1, 50), np.linspace(0, 2, 50)])
    return _raises(lambda: dmp.fit_weights(y, 10, s=np.full(50, 0.5)))


def _api_generalize_phases(fx: Fixtures):
    y = np.stack([np.linspace(0, 1, 50), np.linspace(0, 2, 50)])
    weights = dmp.fit_weights(y, 10)
    return _raises(lambda: dmp.generalize(weights, np.linspace(-1, 3, 20), np.zeros(2), np.ones(2)))


def _api_nearly_closed(fx: Fixtures):
    s = np.linspace(0, 1, 100)
    loop = np.stack([np.sin(2 * np.pi * s), 1 - np.cos(2 * np.pi * s)])
    loop[:, -1] = loop[:, 0] + 1e-4
    weights = dmp.fit_weights(loop, 10)
    try:
        path = dmp.generalize(weights, s, np.zeros(2), np.ones(2))
    except ValueError as error:
        return "refused", str(error).splitlines()[0][:160]
    # A start-goal span near zero must not scale the loop up by 1 / span (K_s of Eq. 2).
    extent = np.ptp(path, axis=1).max()
    if extent > 10.0 * (np.ptp(loop, axis=1).max() + 1.0):
        return "silent", f"the generalised loop spans {extent:.3g} (the demo 2)"
    return "done right", f"the generalised loop spans {extent:.3g} (the demo 2): not scaled by K_s"


def _api_grazing_ray(fx: Fixtures):
    # Camera 1 m above the plane z = 0, optical axis (camera +z) along world +x: the ray of
    # pixel row 240.5 is parallel to the plane, row 241 meets it about 1000 m away.
    R_WC = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    X_WC = RigidTransform(R_WC, [0.0, 0.0, 1.0])

    def project():
        system = ImageToPlaneProjection(500.0, 500.0, 320.0, 240.0, [0, 0, 0], [0, 0, 1], X_WC)
        context = system.CreateDefaultContext()
        system.get_input_port(0).FixValue(context, [320.0, 241.0])
        p_W = system.get_output_port(0).Eval(context)
        if not np.all(np.isfinite(p_W)):
            raise ValueError("no point (non-finite)")
        return p_W

    return _raises(project)


# The annotate server, started as `rgb2dmp annotate --images` and spoken to over HTTP.


class Server:
    """`rgb2dmp annotate --images DIR --out OUT` on a free port, for the server cases."""

    def __init__(self, fx: Fixtures):
        images = fx.fresh("images")
        images.mkdir()
        cv2.imwrite(str(images / "a.png"), np.full((480, 640, 3), 200, np.uint8))
        cv2.imwrite(str(images / "b.png"), np.full((480, 640, 3), 100, np.uint8))
        self.out = fx.fresh("annotated")
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        command = [
            sys.executable,
            "-c",
            f"import sys; from {_cli_module()} import main; sys.exit(main())",
        ]
        self.process = subprocess.Popen(
            command
            + [
                "annotate",
                "--images",
                str(images),
                "--out",
                str(self.out),
                "--port",
                str(self.port),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=_default_sigint,
        )
        deadline = time.time() + 90
        while time.time() < deadline:
            try:
                self.request("GET", "/api/state")
                break
            except OSError:
                time.sleep(0.5)
        page = self.request("GET", "/")[1].decode("utf-8", "replace")
        match = re.search(r'name="(?:csrf-)?token" content="([^"]+)"', page) or re.search(
            r'data-token="([^"]+)"', page
        )
        self.token = match.group(1) if match else None

    def request(self, method, path, body=None, headers=None, host=None):
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
        headers = dict(headers or {})
        connection.putrequest(method, path, skip_host=True)
        connection.putheader("Host", host or f"127.0.0.1:{self.port}")
        for key, value in headers.items():
            connection.putheader(key, value)
        data = body.encode() if isinstance(body, str) else body
        connection.putheader("Content-Length", str(len(data or b"")))
        connection.endheaders(data)
        response = connection.getresponse()
        return response.status, response.read()

    def stored(self) -> int:
        return sum(1 for _ in self.out.rglob("demo.json"))

    def close(self):
        self.process.send_signal(signal.SIGINT)
        try:
            self.process.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.process.kill()


_SERVER: Server | None = None


def _server(fx: Fixtures) -> Server:
    global _SERVER
    if _SERVER is None:
        _SERVER = Server(fx)
    return _SERVER


def _judge_http(status: int, stored_before: int, stored_after: int) -> tuple[str, str]:
    if stored_after != stored_before:
        return "silent", f"{status}: a sample was stored"
    if status >= 500:
        return "traceback", f"status {status}"
    if 400 <= status < 500:
        return "refused", f"status {status}"
    return "silent", f"status {status}"


def _post_case(
    body: str,
    content_type: str,
    origin: str | None,
    token: bool,
    path: str = "/api/submit",
    host: str | None = None,
):
    def case(fx: Fixtures):
        server = _server(fx)
        state = json.loads(server.request("GET", "/api/state")[1])
        scene = state.get("scene", {}).get("name") if isinstance(state.get("scene"), dict) else None
        scene = scene or state.get("current") or "a"
        headers = {"Content-Type": content_type}
        if origin is not None:
            headers["Origin"] = origin
        if token and server.token:
            headers["X-Annotate-Token"] = server.token
        before = server.stored()
        status, _ = server.request("POST", path, body.replace("SCENE", str(scene)), headers, host)
        return _judge_http(status, before, server.stored())

    return case


_PATH = '{"scene": "SCENE", "path": [[300, 200], [320, 150], [340, 90], [360, 60]]}'


def _get_case(path: str, host: str):
    def case(fx: Fixtures):
        server = _server(fx)
        status, _ = server.request("GET", path, host=host)
        return (
            ("refused", f"status {status}")
            if 400 <= status < 500
            else (
                ("traceback", f"status {status}")
                if status >= 500
                else ("silent", f"status {status}")
            )
        )

    return case


def _symlink_case(fx: Fixtures):
    server = _server(fx)
    link_dir = server.out / "annotate"
    link_dir.mkdir(parents=True, exist_ok=True)
    link = link_dir / "passwd"
    if not link.exists():
        link.symlink_to("/etc/passwd")
    status, body = server.request("GET", "/files/passwd")
    if status == 200 and b"root" in body:
        return "silent", "a file outside the output folder was served"
    return ("refused", f"status {status}") if status < 500 else ("traceback", f"status {status}")


CASES: list[tuple[str, str, Callable[[Fixtures], tuple[str, str]], bool]] = [
    # (area, name, case, needs the real set)
    ("data", "zero-length path evaluated", _data_zero_length_path, True),
    ("data", "weights x1000 evaluated", _data_weights_not_fitting_evaluate, True),
    ("data", "weights x1000 drawn", _data_weights_not_fitting_show, True),
    ("checkpoints", "bit rot evaluated", _ckpt_bit_rot_evaluate, True),
    ("checkpoints", "bit rot copied", _ckpt_bit_rot_copy, False),
    ("checkpoints", "bit rot trained on (--init-from)", _ckpt_bit_rot_init_from, True),
    ("checkpoints", "grasp copy keeps segmenter/", _ckpt_copy_keeps_segmenter, False),
    ("checkpoints", "grasp checkpoint to --task unveil", _ckpt_grasp_to_unveil, False),
    ("commands", "episodes on a checkpoint's training scenes", _seeds_training_scenes, False),
    ("commands", "generate-demos on the table's scenes", _seeds_demos_on_table, False),
    ("commands", "generate-demos into the real set", _seeds_demos_into_real, True),
    ("commands", "train --average-from beyond --epochs", _train_average_beyond_epochs, True),
    ("commands", "train --lr inf", _lost_train_lr_inf, True),
    ("commands", "generate-demos resumed with another --seed", _lost_generation_seed, False),
    ("commands", "episodes refused: --out left", _lost_episodes_out, False),
    ("commands", "vary-grasp-demos refused: --out left", _lost_vary_out, True),
    ("commands", "train-segmenter refused: --out left", _lost_segmenter_out, False),
    ("commands", "train-side refused: --out left", _lost_side_out, True),
    ("commands", "episodes --ray 127.0.0.1:1", _hang_ray_port, False),
    ("commands", "train --out an existing file", _tb_train_out_file, True),
    ("commands", "generate-demos --out an existing file", _tb_demos_out_file, False),
    ("commands", "evaluate --overlays an existing file", _tb_overlays_file, True),
    ("commands", "evaluate --batch-size 0", _evaluate_option("--batch-size", "0"), True),
    ("commands", "evaluate --threads 0", _evaluate_option("--threads", "0"), True),
    ("commands", "evaluate --workers -1", _evaluate_option("--workers", "-1"), True),
    ("commands", "train --input-size 1", _train_option("--input-size", "1"), True),
    ("commands", "train --n-kernels 1", _train_option("--n-kernels", "1"), True),
    ("commands", "--ray notanaddress", _ray_address("notanaddress"), False),
    ("commands", "--ray ray://127.0.0.1:1", _ray_address("ray://127.0.0.1:1"), False),
    ("commands", "vary-grasp-demos without meta.scene_seed", _tb_vary_without_scene_seed, True),
    ("commands", "Ctrl-C in train, then resume", _tb_train_ctrl_c, True),
    ("commands", "dmp-demo --n-kernels 100000", _tb_dmp_demo_kernels, False),
    ("api", "fit_weights phases outside [0, 1]", _api_phases_outside, False),
    ("api", "fit_weights phases all equal", _api_phases_equal, False),
    ("api", "generalize phases outside [0, 1]", _api_generalize_phases, False),
    ("api", "nearly closed path generalised", _api_nearly_closed, False),
    ("api", "grazing ray projected", _api_grazing_ray, False),
    (
        "server",
        "cross-site text/plain submit",
        _post_case(_PATH, "text/plain", "http://attacker.example", False),
        False,
    ),
    (
        "server",
        "Origin null form submit",
        _post_case("scene=SCENE&path=1", "application/x-www-form-urlencoded", "null", False),
        False,
    ),
    (
        "server",
        "cross-site skip",
        _post_case(
            '{"scene": "SCENE"}', "text/plain", "http://attacker.example", False, "/api/skip"
        ),
        False,
    ),
    (
        "server",
        "JSON submit without the token",
        _post_case(_PATH, "application/json", None, False),
        False,
    ),
    (
        "server",
        "rebinding: POST with Host attacker.example",
        _post_case(_PATH, "application/json", None, True, host="attacker.example"),
        False,
    ),
    ("server", "rebinding: GET /api/state", _get_case("/api/state", "attacker.example:80"), False),
    (
        "server",
        "rebinding: GET an image",
        _get_case("/api/scenes/0/image.png", "attacker.example:80"),
        False,
    ),
    ("server", "symlink out of the output folder", _symlink_case, False),
    (
        "server",
        "100,000-deep JSON",
        _post_case("[" * 100000 + "]" * 100000, "application/json", None, True),
        False,
    ),
    (
        "server",
        "5,000-digit integer",
        _post_case(
            '{"scene": "SCENE", "path": [[' + "9" * 5000 + ", 1], [2, 3]]}",
            "application/json",
            None,
            True,
        ),
        False,
    ),
    (
        "server",
        "drawn closed loop",
        _post_case(
            '{"scene": "SCENE", "path": [[300, 200], [350, 150], [300, 100], [250, 150], '
            "[300, 200]]}",
            "application/json",
            None,
            True,
        ),
        False,
    ),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data", type=Path, default=ROOT.parent / "shared" / "datasets" / "unveil_real"
    )
    parser.add_argument("--only", help="one area: " + ", ".join(sorted({c[0] for c in CASES})))
    parser.add_argument("--case", help="only the cases whose name holds this text")
    parser.add_argument("--json", action="store_true", help="print the records as JSON too")
    args = parser.parse_args()
    real = Path(os.environ.get("RGB2DMP_REAL_DATA", args.data))
    real = real if (real / "train").is_dir() else None

    records = []
    with tempfile.TemporaryDirectory(prefix="rgb2dmp_probe_") as tmp:
        fx = Fixtures(Path(tmp), real)
        try:
            for area, name, case, needs_real in CASES:
                if args.only and area != args.only:
                    continue
                if args.case and args.case not in name:
                    continue
                if needs_real and real is None:
                    print(f"{area:12s} {name}: skipped (no real demo set at {args.data})")
                    continue
                start = time.perf_counter()
                try:
                    outcome, line = case(fx)
                except Exception as error:  # noqa: BLE001 - a probe failure, said and counted
                    outcome, line = "traceback", f"probe: {type(error).__name__}: {error}"
                seconds = time.perf_counter() - start
                records.append({"area": area, "case": name, "outcome": outcome, "line": line})
                print(f"{area:12s} {name}: {outcome} ({seconds:.0f} s) {line}", flush=True)
        finally:
            if _SERVER is not None:
                _SERVER.close()
    counts = {area: Counter() for area in dict.fromkeys(r["area"] for r in records)}
    for record in records:
        counts[record["area"]][record["outcome"]] += 1
    print()
    print(f"{'area':12s} " + " ".join(f"{o:>10s}" for o in OUTCOMES))
    for area, count in counts.items():
        print(f"{area:12s} " + " ".join(f"{count[o]:10d}" for o in OUTCOMES))
    total = Counter(r["outcome"] for r in records)
    print(f"{'all':12s} " + " ".join(f"{total[o]:10d}" for o in OUTCOMES))
    if args.json:
        print(json.dumps(records, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
