"""Scene seed registry: which scene seeds each use may take, and the checks that keep them apart.

Scene seed ranges (disjoint, so no evaluation scene was ever seen in training):
    SIM_DEMO_SEEDS: the sim demos. ``rgb2dmp generate-demos --n N --seed S --max-scenes 3``
        tries the scenes S + slot + j * N, j < 3, i.e. [S, S + 3 N): [1000, 1429) for the 143
        default-view demos (N = 143, S = 1000), [10000, 11200) for the 400 extra default-view
        ones (S = 10000), [20000, 21500) for the 500 random-view ones (S = 20000), [30000,
        31440) and [40000, 41440) for the two sets of 480 random-view ones on mixed
        backgrounds (S = 30000, 40000), [50000, 50720) for 240 more with the tool arm's side
        first (S = 50000, --first-side tool), [60000, 61080) for 360 on each scene's own
        foliage background (S = 60000, --background foliage), [70000, 71200) for 400
        random-view ones on mixed backgrounds with the rule "camera" (S = 70000), [80000,
        80480) for 160 default-view ones likewise (S = 80000), [90000, 93000) for the mock-up
        vine's demos (--vine mockup: train S = 90000, dev S = 92000).
    EVAL_RANDOM_VIEW_SEEDS (27 scenes), EVAL_BUSY_SEEDS (17 scenes): the success table.
    EVAL_LARGE_SEEDS: 800 more scenes for the success table's policies.
    MOCKUP_EVAL_SEEDS (80), MOCKUP_BUSY_SEEDS (40): the mock-up vine's success tables;
    MOCKUP_VALIDATION_SEEDS: choosing on the mock-up vine.
    TEST_SEEDS: the regression tests (tests/test_episodes.py) and examples/unveil.py.
    VALIDATION_SEEDS: choosing between models and settings.

Grasp scenes (the clutter table; disjoint from the above and from each other):
    GRASP_DEMO_SEEDS: the grasp demos. GRASP_VALIDATION_SEEDS: choosing between grasp models
    and settings. GRASP_TEST_SEEDS: the grasp regression tests and example. GRASP_EVAL_SEEDS:
    the 80 scenes of the grasp success table (20 per target kind: TARGET_KINDS[seed % 4]);
    GRASP_CONFIRM_SEEDS: 80 more, its second sample. DENSE_EVAL_SEEDS: the 80 scenes of the dense
    clutter's success table (``--clutter dense``, 20 per target kind); UNSEEN_EVAL_SEEDS: its 40
    scenes of held-out shapes (``--shapes unseen``).

`training_seeds` reads the scene seeds of a checkpoint's training data, so that `rgb2dmp
episodes` refuses evaluation seeds that a checkpoint was trained on (`check_training_seeds`);
`check_demo_scenes` keeps `rgb2dmp generate-demos` to its task's demo seed ranges;
`check_person_scenes` keeps a person's demos (`rgb2dmp annotate`: training data) out of the
ranges that choose and measure (UNVEIL_PERSON_REFUSED, GRASP_PERSON_REFUSED).
"""

from __future__ import annotations

import json
from pathlib import Path

from rgb2dmp.learned.checkpoint import CONFIG_FILE, load_config
from rgb2dmp.learned.side_checkpoint import is_side_checkpoint, load_side_config
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import dataset_roots

__all__ = [
    "EVAL_BUSY_SEEDS",
    "EVAL_LARGE_SEEDS",
    "EVAL_RANDOM_VIEW_SEEDS",
    "GRASP_CONFIRM_SEEDS",
    "DENSE_EVAL_SEEDS",
    "UNSEEN_EVAL_SEEDS",
    "GRASP_DEMO_SEEDS",
    "GRASP_PERSON_REFUSED",
    "GRASP_EVAL_SEEDS",
    "GRASP_TEST_SEEDS",
    "MOCKUP_BUSY_SEEDS",
    "MOCKUP_EVAL_SEEDS",
    "MOCKUP_VALIDATION_SEEDS",
    "GRASP_VALIDATION_SEEDS",
    "SIM_DEMO_SEEDS",
    "TEST_SEEDS",
    "UNVEIL_PERSON_REFUSED",
    "VALIDATION_SEEDS",
    "SEGMENTATION_SEEDS",
    "check_demo_scenes",
    "check_person_scenes",
    "check_training_seeds",
    "parse_seeds",
    "training_seeds",
]

SIM_DEMO_SEEDS = (
    range(1000, 1429),
    range(10000, 11200),
    range(20000, 21500),
    range(30000, 31440),
    range(40000, 41440),
    range(50000, 50720),
    range(60000, 61080),
    range(70000, 71200),
    range(80000, 80480),
    range(90000, 93000),
)
"""Scene seed ranges the sim demos may use (see the module docstring)."""

EVAL_RANDOM_VIEW_SEEDS = range(5000, 5027)
"""The 27 new scenes of the random-viewpoint success table."""

EVAL_BUSY_SEEDS = range(6000, 6017)
"""The 17 new scenes of the busy-background success table."""

TEST_SEEDS = range(7000, 7100)
"""Scene seeds reserved for the regression tests and the example (examples/unveil.py)."""

VALIDATION_SEEDS = range(8000, 8100)
"""Scene seeds for choosing between models and settings (8000-8039 with random viewpoints,
8040-8059 on the busy background), so that the success table's scenes measure the choice
instead of making it."""

EVAL_LARGE_SEEDS = range(9000, 9800)
"""800 more new scenes, to measure the success table's policies with a smaller spread:
9000-9099, 9200-9299 and 9400-9599 with random viewpoints, 9100-9199, 9300-9399 and 9600-9799
on the busy background; never used to choose."""


MOCKUP_EVAL_SEEDS = range(140000, 140080)
"""The 80 new mock-up vine scenes (--vine mockup) of its random-viewpoint success table."""

MOCKUP_BUSY_SEEDS = range(140100, 140140)
"""The 40 new mock-up vine scenes of its table on photographs (--background-images)."""

MOCKUP_VALIDATION_SEEDS = range(140200, 140300)
"""Mock-up vine scenes for choosing between models and settings."""


GRASP_DEMO_SEEDS = range(120000, 130000)
"""Scene seeds the grasp demos may use."""

GRASP_VALIDATION_SEEDS = range(130000, 130200)
"""Grasp scenes for choosing between models and settings."""

GRASP_TEST_SEEDS = range(130200, 130300)
"""Grasp scenes of the regression tests and the example."""

GRASP_EVAL_SEEDS = range(130300, 130380)
"""The 80 new scenes of the grasp success table, 20 per target kind; never used to choose."""

GRASP_CONFIRM_SEEDS = range(130400, 130480)
"""80 more new grasp scenes, 20 per target kind, to confirm a success-table change measured on
GRASP_EVAL_SEEDS with a second sample; never used to choose."""

DENSE_EVAL_SEEDS = range(130500, 130580)
"""The 80 new scenes of the dense clutter's success table (``--clutter dense``), 20 per target
kind; never used to choose."""

UNSEEN_EVAL_SEEDS = range(130600, 130640)
"""The 40 new dense scenes of held-out shapes (``--clutter dense --shapes unseen``), 10 per
target kind; never used to choose."""

SEGMENTATION_SEEDS = {
    "train": range(100000, 103000),
    "dev": range(103000, 103200),
    "test": range(103200, 103400),
}
"""Clutter scene seeds of the segmentation data (`rgb2dmp generate-segmentation`), by split;
disjoint from every other range here."""


def parse_seeds(text: str) -> range:
    """The seeds of ``A:B`` (A inclusive, B exclusive, 0 <= A < B), or of a single ``A``.

    Raises:
        InputError: anything else (the message names --seeds).
    """
    parts = str(text).split(":")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise InputError(f"--seeds must be A:B with integers 0 <= A < B; got {text!r}") from None
    if len(values) == 1:
        values = [values[0], values[0] + 1]
    if len(values) != 2 or values[0] < 0 or values[1] <= values[0]:
        raise InputError(f"--seeds must be A:B with integers 0 <= A < B; got {text!r}")
    return range(values[0], values[1])


def _range_text(r: range) -> str:
    return f"[{r.start}, {r.stop})"


def _meets(a: range, b: range) -> bool:
    return a.start < b.stop and b.start < a.stop


def _named_ranges() -> list[tuple[str, range]]:
    """Every range of this registry with its name."""
    return [
        *(("SIM_DEMO_SEEDS", r) for r in SIM_DEMO_SEEDS),
        ("EVAL_RANDOM_VIEW_SEEDS", EVAL_RANDOM_VIEW_SEEDS),
        ("EVAL_BUSY_SEEDS", EVAL_BUSY_SEEDS),
        ("TEST_SEEDS", TEST_SEEDS),
        ("VALIDATION_SEEDS", VALIDATION_SEEDS),
        ("EVAL_LARGE_SEEDS", EVAL_LARGE_SEEDS),
        ("GRASP_DEMO_SEEDS", GRASP_DEMO_SEEDS),
        ("GRASP_VALIDATION_SEEDS", GRASP_VALIDATION_SEEDS),
        ("GRASP_TEST_SEEDS", GRASP_TEST_SEEDS),
        ("GRASP_EVAL_SEEDS", GRASP_EVAL_SEEDS),
        ("GRASP_CONFIRM_SEEDS", GRASP_CONFIRM_SEEDS),
        ("DENSE_EVAL_SEEDS", DENSE_EVAL_SEEDS),
        ("UNSEEN_EVAL_SEEDS", UNSEEN_EVAL_SEEDS),
        *((f"SEGMENTATION_SEEDS[{split!r}]", r) for split, r in SEGMENTATION_SEEDS.items()),
    ]


def _met(scenes: range, names: tuple[str, ...] | None = None) -> str:
    """The registry's ranges (of `names`; None: all) that `scenes` meets: "NAME [a, b), ..."."""
    return ", ".join(
        f"{name} {_range_text(r)}"
        for name, r in _named_ranges()
        if (names is None or name in names) and _meets(r, scenes)
    )


def check_demo_scenes(task: str, demo_seeds: str, scenes: range, tried_by: str) -> None:
    """Refuses demo scenes outside a task's demo seed ranges.

    Args:
        task: the task's name, for the message.
        demo_seeds: the name of its ranges in this registry, e.g. "SIM_DEMO_SEEDS" (`scenes`
            within one of them) or "GRASP_DEMO_SEEDS".
        scenes: every scene seed a run would try, consecutive.
        tried_by: the arguments that give `scenes`, for the message.

    Raises:
        InputError: a scene outside them, naming the registry's ranges the scenes meet.
    """
    ranges = [r for name, r in _named_ranges() if name == demo_seeds]
    assert ranges, f"no seed range named {demo_seeds!r}"
    if any(r.start <= scenes.start and scenes.stop <= r.stop for r in ranges):
        return
    allowed = (
        f"{demo_seeds} {_range_text(ranges[0])}"
        if len(ranges) == 1
        else f"one range of {demo_seeds} ({', '.join(_range_text(r) for r in ranges)})"
    )
    met = _met(scenes)
    raise InputError(
        f"--task {task} scene seeds must lie in {allowed}; {tried_by} use {_range_text(scenes)}"
        + (f", which meet {met}" if met else "")
    )


UNVEIL_PERSON_REFUSED = {
    "EVAL_RANDOM_VIEW_SEEDS": "the random-viewpoint success table",
    "EVAL_BUSY_SEEDS": "the busy-background success table",
    "EVAL_LARGE_SEEDS": "the 800 larger-sample scenes",
    "VALIDATION_SEEDS": "choosing between models",
    "TEST_SEEDS": "the regression tests and the example",
    "MOCKUP_EVAL_SEEDS": "the mock-up vine's random-viewpoint success table",
    "MOCKUP_BUSY_SEEDS": "the mock-up vine's photograph success table",
    "MOCKUP_VALIDATION_SEEDS": "choosing on the mock-up vine",
}
"""The ranges a person's unveil demos stay out of, with their use (`check_person_scenes`)."""

GRASP_PERSON_REFUSED = {
    "GRASP_VALIDATION_SEEDS": "choosing between grasp models",
    "GRASP_TEST_SEEDS": "the grasp regression tests and the example",
    "GRASP_EVAL_SEEDS": "the grasp success table",
    "GRASP_CONFIRM_SEEDS": "the grasp success table's second sample",
    "SEGMENTATION_SEEDS": "the segmentation data",
}
"""The ranges a person's grasp demos stay out of, with their use (`check_person_scenes`)."""


def check_person_scenes(scenes: range, refused: dict[str, str], suggested: str) -> None:
    """Refuses scene seeds of a person's demos (`rgb2dmp annotate`) in the ranges that choose
    and measure: a person's demos are training data.

    Args:
        scenes: the scene seeds asked for (``--seeds``).
        refused: names of this registry's ranges (SEGMENTATION_SEEDS: each split's) -> what
            they are for, in the order checked: UNVEIL_PERSON_REFUSED or GRASP_PERSON_REFUSED.
        suggested: the seeds to use instead, for the message (e.g. "1000:1143
            (SIM_DEMO_SEEDS)").

    Raises:
        InputError: `scenes` meet a refused range; the message names the first one.
    """
    named = _named_ranges()
    for name, use in refused.items():
        for label, r in named:
            if label.split("[")[0] == name and _meets(r, scenes):
                overlap = f"{scenes.start}:{scenes.stop} overlaps {label} {_range_text(r)}"
                raise InputError(
                    f"--seeds {overlap} ({use}); "
                    "a person's demos are training data: use scenes outside the evaluation, "
                    f"validation and test ranges, e.g. {suggested}"
                )


def training_seeds(checkpoint: str | Path) -> tuple[set[int], str | None]:
    """Scene seeds of a checkpoint's training data, when all of its data folders are readable.

    Reads ``train_config.data`` of the checkpoint's config (one folder or a list; relative
    paths from the current directory, as the training ran) and, for a run that started from
    another checkpoint's weights (``init_from``, relative likewise), that checkpoint's training
    seeds in turn; for a side checkpoint its ``data`` and its path checkpoint's. Collects
    ``meta.scene_seed`` and ``meta.scenes_rejected`` of every sample.

    Returns:
        (seeds, the folders read joined by ", "), or (empty set, None) when any folder or
        checkpoint of that chain is not there (the seeds cannot all be known).
    """
    if is_side_checkpoint(checkpoint):
        config = load_side_config(checkpoint)
        data, parent = config["data"], Path(checkpoint) / config["paths_checkpoint"]
    else:
        config = load_config(checkpoint)
        data = config.get("train_config", {}).get("data")
        parent = config.get("init_from")
    folders = dataset_roots(data) if data else []
    if not folders or not all(f.is_dir() for f in folders):
        return set(), None
    seeds: set[int] = set()
    read = [str(f) for f in folders]
    if parent is not None:
        if not (Path(parent) / CONFIG_FILE).is_file():
            return set(), None
        parent_seeds, parent_read = training_seeds(parent)
        if parent_read is None:
            return set(), None
        seeds |= parent_seeds
        read.append(parent_read)
    for demo in (demo for f in folders for demo in f.glob("*/*/demo.json")):
        try:
            meta = json.loads(demo.read_text(encoding="utf-8")).get("meta", {})
        except (json.JSONDecodeError, UnicodeDecodeError, OSError):
            continue
        if isinstance(meta.get("scene_seed"), int):
            seeds.add(meta["scene_seed"])
        seeds.update(s for s in meta.get("scenes_rejected", []) if isinstance(s, int))
    return seeds, ", ".join(read)


def check_training_seeds(checkpoint: str | Path, seeds: range) -> list[str]:
    """Refuses episode seeds a checkpoint may have been trained on: the scenes of its training
    data (`training_seeds`), or, where those cannot all be read, every demo scene
    (SIM_DEMO_SEEDS and GRASP_DEMO_SEEDS).

    Returns:
        Notes for the run: one where the training data was not found.

    Raises:
        InputError: `seeds` meet those scenes (the message names them).
    """
    trained, data = training_seeds(checkpoint)
    described = f"--seeds {seeds.start}:{seeds.stop}"
    if data is not None:
        overlap = sorted(set(seeds) & trained)
        if overlap:
            raise InputError(
                f"{described} overlaps the training scenes of {checkpoint} (data {data}): "
                f"{overlap[:10]}; pick seeds outside them"
            )
        return []
    demos = _met(seeds, ("SIM_DEMO_SEEDS", "GRASP_DEMO_SEEDS"))
    if demos:
        raise InputError(
            f"{described} meets the demo scenes {demos}, and the training data of {checkpoint} "
            "is not found, so its training scenes are not known; pick seeds outside the demo "
            f"ranges, e.g. in VALIDATION_SEEDS {_range_text(VALIDATION_SEEDS)}"
        )
    return [f"training data of {checkpoint} not found; seeds not checked against it"]
