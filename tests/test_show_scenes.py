"""`rgb2dmp show-scenes`: real images beside simulated renders, and the likeness statistics."""

import json
import math

import cv2
import numpy as np
import pytest

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.unveil.scene_sheet import (
    STAT_NAMES,
    TILE_WH,
    image_stats,
    likeness_rows,
    real_images,
    set_summary,
)
from rgb2dmp.system.errors import InputError

RED, BLUE = (255, 0, 0), (0, 0, 255)


def _solid(rgb, size_hw=(480, 640)) -> np.ndarray:
    return np.full((*size_hw, 3), rgb, dtype=np.uint8)


def _real_set(root, colours: dict[str, tuple]) -> None:
    """A real set's train split: one folder per name holding a solid 640 x 480 rgb.png."""
    for name, rgb in colours.items():
        folder = root / "train" / name
        folder.mkdir(parents=True)
        cv2.imwrite(str(folder / "rgb.png"), cv2.cvtColor(_solid(rgb), cv2.COLOR_RGB2BGR))


def test_a_pure_green_image_is_all_green_with_its_hsv_and_no_edges():
    stats = image_stats(_solid((0, 255, 0)))
    assert stats["green_fraction"] == 1.0
    assert stats["white_fraction"] == 0.0
    assert stats["green_hue_deg"] == pytest.approx(120.0)
    assert stats["green_saturation"] == 1.0 and stats["green_value"] == 1.0
    assert stats["edge_density"] == 0.0


def test_white_and_grape_yellow_pixels_are_not_leaf_green():
    white = image_stats(_solid((245, 245, 245)))
    assert white["white_fraction"] == 1.0 and white["green_fraction"] == 0.0
    assert white["green_hue_deg"] is None and white["green_value"] is None
    grape = cv2.cvtColor(np.full((4, 4, 3), (26, 131, 128), np.uint8), cv2.COLOR_HSV2RGB)
    assert image_stats(grape)["green_fraction"] == 0.0  # 52 deg: the real set's grapes
    leaf = cv2.cvtColor(np.full((4, 4, 3), (35, 138, 60), np.uint8), cv2.COLOR_HSV2RGB)
    assert image_stats(leaf)["green_fraction"] == 1.0  # 70 deg: the real set's leaves


def test_edge_density_counts_the_pixels_of_a_step_edge():
    image = _solid((0, 0, 0))
    image[:, 320:] = 255
    density = image_stats(image)["edge_density"]
    assert 1 / 640 <= density <= 2 / 640  # one vertical line, one or two pixels wide


def test_set_summary_gives_mean_and_sample_sd_over_the_images_where_defined():
    summary = set_summary([image_stats(_solid((0, 255, 0))), image_stats(_solid((255,) * 3))])
    assert summary["green_fraction"] == {"mean": 0.5, "sd": pytest.approx(math.sqrt(0.5)), "n": 2}
    assert summary["green_hue_deg"] == {"mean": pytest.approx(120.0), "sd": None, "n": 1}
    rows = likeness_rows(summary, set_summary([image_stats(_solid((255,) * 3))]))
    assert [r[0] for r in rows] == ["statistic", *STAT_NAMES]
    assert rows[STAT_NAMES.index("green_hue_deg") + 1][1:] == ("120.0 +- - (n 1)", "-")


def test_real_images_are_the_first_by_name_or_a_seeded_sorted_choice(tmp_path):
    names = [f"s{k}" for k in range(5)]
    _real_set(tmp_path, {n: RED for n in reversed(names)})
    assert [n for n, _ in real_images(tmp_path, "train", 2)] == ["s0", "s1"]
    picked = [n for n, _ in real_images(tmp_path, "train", 3, seed=4)]
    assert picked == [n for n, _ in real_images(tmp_path, "train", 3, seed=4)]
    assert picked == sorted(picked) and len(set(picked)) == 3
    choices = {tuple(n for n, _ in real_images(tmp_path, "train", 3, seed=s)) for s in range(6)}
    assert len(choices) > 1
    with pytest.raises(InputError, match="--count 6"):
        real_images(tmp_path, "train", 6)


def test_a_real_image_of_another_size_is_refused_naming_its_file(tmp_path):
    folder = tmp_path / "train" / "small"
    folder.mkdir(parents=True)
    cv2.imwrite(str(folder / "rgb.png"), _solid(RED, (240, 320)))
    with pytest.raises(InputError, match="small/rgb.png.*640x480"):
        real_images(tmp_path, "train", 1)


def test_a_missing_real_set_is_one_error_line_naming_real(tmp_path, capsys):
    argv = ["show-scenes", "--seeds", "0:1", "--out", str(tmp_path / "s.png")]
    assert cli.main([*argv, "--real", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--real" in err and "Traceback" not in err
    _real_set(tmp_path / "real", {"a": RED})
    assert cli.main([*argv, "--real", str(tmp_path / "real"), "--split", "dev"]) == 2
    assert "split 'dev'" in capsys.readouterr().err
    assert not (tmp_path / "s.png").exists()


def test_an_existing_output_file_and_too_many_renders_are_refused(tmp_path, capsys):
    _real_set(tmp_path / "real", {"a": RED})
    out = tmp_path / "s.png"
    out.write_bytes(b"kept")
    argv = ["show-scenes", "--real", str(tmp_path / "real"), "--count", "1", "--seeds", "0:1"]
    assert cli.main([*argv, "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err and out.read_bytes() == b"kept"
    assert cli.main([*argv, "--out", str(tmp_path / "t.png"), "--stats", str(out)]) == 2
    assert "--stats" in capsys.readouterr().err
    assert cli.main([*argv[:-1], "0:25", "--out", str(tmp_path / "t.png")]) == 2
    assert "--seeds: at most 24" in capsys.readouterr().err


def test_the_sheet_puts_two_real_images_left_and_one_render_right(tmp_path, capsys):
    _real_set(tmp_path / "real", {"b_second": BLUE, "a_first": RED})
    out, stats = tmp_path / "sheet" / "s.png", tmp_path / "sheet" / "s.json"
    argv = ["show-scenes", "--real", str(tmp_path / "real"), "--count", "2", "--seeds", "7:8"]
    assert cli.main([*argv, "--out", str(out), "--stats", str(stats)]) == 0
    assert "green_fraction" in capsys.readouterr().out
    sheet = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB)
    (w, h), header, gap, row_h = TILE_WH, 28, 16, 20
    assert sheet.shape == (header + 2 * h + (len(STAT_NAMES) + 2) * row_h, 2 * w + gap, 3)
    below_label = slice(17, h)  # under each tile's label strip
    first = sheet[header : header + h][below_label, :w]
    second = sheet[header + h : header + 2 * h][below_label, :w]
    assert np.all(first == RED) and np.all(second == BLUE)
    render = sheet[header : header + h][below_label, w + gap :]
    assert image_stats(render)["green_fraction"] > 0.005  # the vine's leaves
    assert np.all(sheet[header + h + 17 : header + 2 * h, w + gap :] == 255)  # no second render
    record = json.loads(stats.read_text())
    assert list(record["real"]["images"]) == ["a_first", "b_second"]
    assert record["real"]["summary"]["green_fraction"] == {"mean": 0.0, "sd": 0.0, "n": 2}
    assert list(record["sim"]["images"]) == ["7"] and record["sim"]["vine"] == "sparse"
