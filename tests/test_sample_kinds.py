"""Sample kinds (what a sample's path holds, read from its demo.json) and the format modules
that read and write samples where torch and Drake are absent (the simulators' side)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import CHECKPOINTS
from helpers import untrained_checkpoint

from rgb2dmp.learned.dataset import DemoDataset, checkpoint_kind
from rgb2dmp.learned.evaluate import evaluate_checkpoint
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import GRASP_KIND, SAMPLE_KINDS, XY_KIND, path_scale, sample_kind
from rgb2dmp.system.sample_sets import SPLITS, list_samples
from rgb2dmp.system.samples import load_sample, write_sample

IMAGE = np.full((480, 640, 3), 180, np.uint8)
S = np.linspace(0.0, 1.0, 30)
XY_PATH = np.stack([250 + 100 * S, 150 + 60 * S], axis=1)
GRASP_PATH = np.c_[XY_PATH, np.full(len(S), 0.4)]
MASK = np.zeros((480, 640), bool)
MASK[200:240, 300:340] = True
GRASP_META = {"task": "grasp", "target_kind": "box"}


def test_samples_are_written_and_read_without_torch_or_drake(tmp_path):
    """The simulators write samples and the checks read them in a process that cannot import
    torch, torchvision or Drake: the format modules need neither."""
    code = f"""
import sys

class Blocked:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "torchvision", "pydrake"):
            raise ImportError(f"{{name}} is not installed here")

sys.meta_path.insert(0, Blocked())
import numpy as np
from rgb2dmp.system.sample_sets import dataset_hash, list_samples
from rgb2dmp.system.samples import is_complete_sample, load_sample
from rgb2dmp.system.sample_kinds import GRASP_KIND, XY_KIND
from rgb2dmp.system.samples import write_sample

root = {str(tmp_path)!r}
s = np.linspace(0.0, 1.0, 30)
xy = np.stack([250 + 100 * s, 150 + 60 * s], axis=1)
mask = np.zeros((480, 640), bool)
mask[200:240, 300:340] = True
image = np.full((480, 640, 3), 180, np.uint8)
write_sample(root + "/train/a", image, xy, meta={{"task": "unveil"}})
write_sample(root + "/train/b", image, np.c_[xy, np.full(30, 0.4)],
             meta={{"task": "grasp", "target_kind": "box"}}, target_mask=mask)
a, b = (load_sample(d) for d in list_samples(root, "train"))
assert a.kind is XY_KIND and b.kind is GRASP_KIND and (b.target_mask == mask).all()
assert is_complete_sample(root + "/train/b") and len(dataset_hash(root, "train")) == 64
blocked = [m for m in sys.modules if m.split(".")[0] in ("torch", "torchvision", "pydrake")]
assert not blocked, blocked
print("ok")
"""
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "ok"


def test_each_kind_says_its_dofs_units_and_mask():
    assert XY_KIND.dofs == (("x", "px"), ("y", "px"))
    assert (XY_KIND.n_dofs, XY_KIND.has_mask, XY_KIND.has_yaw) == (2, False, False)
    assert GRASP_KIND.dofs == (("x", "px"), ("y", "px"), ("yaw", "rad"))
    assert (GRASP_KIND.n_dofs, GRASP_KIND.has_mask, GRASP_KIND.has_yaw) == (3, True, True)
    assert [k.name for k in SAMPLE_KINDS] == ["xy", "grasp"]
    for kind in SAMPLE_KINDS:
        assert path_scale(kind.n_dofs).shape == (kind.n_dofs,)
    assert SPLITS == ("train", "dev", "test")


def test_a_samples_kind_is_read_from_its_meta_task(tmp_path, real_data):
    assert sample_kind({}) is XY_KIND and sample_kind({"task": "unveil"}) is XY_KIND
    assert sample_kind(GRASP_META) is GRASP_KIND
    real = load_sample(list_samples(real_data, "dev")[0])
    assert real.kind is XY_KIND and real.meta == {} and real.target_mask is None
    d = write_sample(tmp_path / "g", IMAGE, GRASP_PATH, meta=GRASP_META, target_mask=MASK)
    stored = json.loads((d / "demo.json").read_text())
    assert stored["meta"]["task"] == "grasp" and "kind" not in stored
    assert load_sample(d).kind is GRASP_KIND


def test_a_dataset_has_its_kinds_dofs_and_channels(tmp_path):
    write_sample(tmp_path / "xy" / "train" / "a", IMAGE, XY_PATH)
    write_sample(
        tmp_path / "grasp" / "train" / "a", IMAGE, GRASP_PATH, meta=GRASP_META, target_mask=MASK
    )
    cases = [("xy", False, XY_KIND, 3), ("xy", True, XY_KIND, 1), ("grasp", False, GRASP_KIND, 4)]
    for folder, grayscale, kind, channels in cases:
        data = DemoDataset(tmp_path / folder, "train", input_size=32, grayscale=grayscale)
        assert data.kind is kind and data.in_channels == channels
        item = data[0]
        assert item["image"].shape == (channels, 32, 32)
        assert item["path"].shape == (kind.n_dofs, 50)


def test_a_kind_with_a_mask_refuses_grey_items_and_view_features(tmp_path):
    write_sample(tmp_path / "train" / "a", IMAGE, GRASP_PATH, meta=GRASP_META, target_mask=MASK)
    with pytest.raises(InputError, match="grasp samples need RGB .*, not grey"):
        DemoDataset(tmp_path, "train", grayscale=True)
    with pytest.raises(InputError, match=r"\(--view-features\) are for samples without a target"):
        DemoDataset(tmp_path, "train", view_features=True)


def test_the_shipped_checkpoints_read_the_kind_of_their_data():
    """A checkpoint's config (n_dofs, in_channels, grayscale, unchanged on disk) names the kind
    its network reads; the side network reads none."""
    kinds = {}
    for config_file in sorted(CHECKPOINTS.glob("*/config.json")):
        kinds[config_file.parent.name] = checkpoint_kind(json.loads(config_file.read_text()))
    assert {"unveil_real_resnet18", "unveil_real_vimednet", "grasp_sim_resnet18"} <= set(kinds)
    for name, kind in kinds.items():
        expected = GRASP_KIND if name.startswith("grasp") else XY_KIND
        assert kind is (None if name.endswith("side_net") else expected), name


def test_evaluation_refuses_a_checkpoint_of_no_kind_and_data_of_another(tmp_path):
    write_sample(tmp_path / "data" / "dev" / "a", IMAGE, XY_PATH)
    three_dofs_rgb = untrained_checkpoint(tmp_path / "c3", n_dofs=3)
    with pytest.raises(InputError, match="evaluation needs a checkpoint of a sample kind"):
        evaluate_checkpoint(three_dofs_rgb, tmp_path / "data", ["dev"], log=lambda _: None)
    grasp = untrained_checkpoint(tmp_path / "g", n_dofs=3, in_channels=4)
    with pytest.raises(InputError, match="are xy samples, not grasp samples"):
        evaluate_checkpoint(grasp, tmp_path / "data", ["dev"], log=lambda _: None)
