"""A chunk of tiles per job (chitah.steps.chunk): the chunks, and a rerun that redoes only
the tiles whose inputs or options changed."""

import io
import json
import sys

import pytest

from chitah.steps.chunk import chunks_of, read_manifests, run_chunk


def test_chunks_are_runs_of_tiles_in_name_order():
    tiles = ["t3", "t1", "t10", "t2", "t0"]
    c = chunks_of(tiles, 2)
    assert list(c.values()) == [["t0", "t1"], ["t10", "t2"], ["t3"]]
    assert list(c) == ["t0_x2", "t10_x2", "t3_x1"]
    assert chunks_of(tiles, 1) == {t: [t] for t in sorted(tiles)}  # a job per tile
    assert list(chunks_of(tiles, 100).values()) == [sorted(tiles)]
    assert chunks_of([], 3) == {}
    with pytest.raises(ValueError, match="tiles_per_job"):
        chunks_of(tiles, 0)


class Step:
    """A fake per-tile step: reads ``in/<tile>.txt``, writes ``out/<tile>.txt``."""

    def __init__(self, root, fail_on=None):
        self.root, self.calls, self.fail_on = root, [], fail_on

    def inputs(self, tile):
        return [self.root / "in" / f"{tile}.txt"]

    def outputs(self, tile):
        return [self.root / "out" / f"{tile}.txt"]

    def run(self, tile):
        if tile == self.fail_on:
            raise RuntimeError("a bug")
        self.calls.append(tile)
        print(f"working on {tile}", file=sys.stderr)
        text = self.inputs(tile)[0].read_text()
        self.outputs(tile)[0].parent.mkdir(exist_ok=True)
        self.outputs(tile)[0].write_text(text.upper())
        return {"n": len(text)}

    def __call__(self, tiles, options=None, manifest="m.json"):
        return run_chunk("fake", tiles, self.run, outputs=self.outputs, inputs=self.inputs,
                         options=options or {"a": 1}, manifest=self.root / manifest,
                         logs=lambda t: self.root / "logs" / f"{t}.log",
                         stream=io.StringIO())


@pytest.fixture
def step(tmp_path):
    (tmp_path / "in").mkdir()
    for t in ("a", "b", "c"):
        (tmp_path / "in" / f"{t}.txt").write_text(t * 3)
    return Step(tmp_path)


def test_a_rerun_redoes_only_the_tiles_that_changed(step, tmp_path):
    m = step(["a", "b", "c"])
    assert step.calls == ["a", "b", "c"]
    assert [e["reused"] for e in m["tiles"].values()] == [False] * 3
    assert m["tiles"]["b"]["record"] == {"n": 3}
    assert (tmp_path / "logs/b.log").read_text() == "working on b\n"  # the tile's own log
    assert read_manifests([tmp_path / "m.json"]) == {
        t: [str(tmp_path / "out" / f"{t}.txt")] for t in "abc"}

    step.calls.clear()
    m = step(["a", "b", "c"])  # nothing changed: nothing done
    assert step.calls == [] and all(e["reused"] for e in m["tiles"].values())

    (tmp_path / "in/b.txt").write_text("bbbb")  # a replaced input
    m = step(["a", "b", "c"])
    assert step.calls == ["b"] and (tmp_path / "out/b.txt").read_text() == "BBBB"

    step.calls.clear()
    (tmp_path / "out/c.txt").unlink()  # a lost output
    step(["c", "a"])  # (another chunk of the same tiles: the same records)
    assert step.calls == ["c"]

    step.calls.clear()
    step(["a", "b", "c"], options={"a": 2})  # other options: every tile again
    assert step.calls == ["a", "b", "c"]


def test_a_job_stopped_half_way_keeps_the_tiles_it_finished(step, tmp_path):
    step.fail_on = "c"
    with pytest.raises(RuntimeError, match="a bug"):
        step(["a", "b", "c"])
    assert step.calls == ["a", "b"] and not (tmp_path / "m.json").exists()
    step.fail_on, step.calls = None, []
    m = step(["a", "b", "c"])
    assert step.calls == ["c"]
    assert [t for t, e in m["tiles"].items() if e["reused"]] == ["a", "b"]


def test_a_damaged_record_redoes_the_tile(step, tmp_path):
    step(["a"])
    key = tmp_path / "out/_keys/a.txt.json"
    assert json.loads(key.read_text())["inputs"]
    key.write_text("{not json")
    step.calls.clear()
    step(["a"])
    assert step.calls == ["a"]
