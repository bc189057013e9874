"""`wbvh serve` from outside: runs prepared, sampled and finished on request give the
document `wbvh run --json` prints, samples of several runs interleave, a bad request is
answered with a clear error and the process goes on."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
import trimesh

from harness.merged_document import ProcessesDisagree, merged_document

SETTINGS = ["--resolution", "24x24", "--spp", "1", "--bounces", "1", "--min-sample-ms", "1", "--build-repeat", "1",
            "--counters"]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("serve")
    mesh = trimesh.util.concatenate([trimesh.creation.box(extents=[4, 0.1, 4]),
                                     trimesh.creation.icosphere(subdivisions=2, radius=0.8).apply_translation([0, 1, 0])])
    ply = folder / "scene.ply"
    mesh.export(ply, encoding="binary")
    views = folder / "scene.views.json"
    views.write_text(json.dumps({"views": [
        {"name": "front", "position": [0, 1, 4], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "fov_y_deg": 50.0},
        {"name": "above", "position": [0.3, 5, 0.2], "look_at": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 60.0}]}))
    return ply, views


def serve(wbvh, requests, timeout=240):
    done = subprocess.run([str(wbvh), "serve"], input="".join(json.dumps(r) + "\n" for r in requests),
                          capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in done.stdout.splitlines()]


def arguments(scene, *extra):
    return ["--scene", str(scene[0]), "--views", str(scene[1]), *SETTINGS, *extra]


def without_times(value):
    """A document with what changes from one measurement to the next left out: times,
    rates, interference, the clocks' agreement, and how many renders a sample took (judged
    by a timed probe), with the rays and launches summed over them."""
    if isinstance(value, dict):
        return {k: without_times(v) for k, v in value.items()
                if not any(word in k for word in ("ms", "mrps", "interference", "pipeline_compile", "discovered",
                                                  "renders_per_sample", "rays", "clock_check", "launches"))}
    if isinstance(value, list):
        return [without_times(v) for v in value]
    return value


def test_prepare_sample_finish_gives_the_document_of_wbvh_run(wbvh, scene):
    replies = serve(wbvh, [
        {"request": "prepare", "run": "w4", "arguments": arguments(scene, "--arity", "4")},
        {"request": "prepare", "run": "bin", "arguments": arguments(scene, "--arity", "2")},
        *[{"request": "sample", "run": run} for run in ("w4", "bin", "bin", "w4", "w4", "bin")],
        {"request": "finish", "run": "w4"},
        {"request": "finish", "run": "bin"},
        {"request": "quit"}])
    assert all(reply["ok"] for reply in replies), replies
    samples = [reply["sample"] for reply in replies if "sample" in reply]
    assert len(samples) == 6 and all(s["primary"]["rays"] > 0 and s["primary"]["ms"] > 0 and s["wall_ms"] > 0
                                     and s["process_cpu_ms"] > 0 for s in samples)
    served = next(reply["document"] for reply in replies if reply.get("run") == "w4" and "document" in reply)
    run = subprocess.run([str(wbvh), "--json", "run", *arguments(scene, "--arity", "4", "--repeat", "3")],
                         capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr
    alone = json.loads(run.stdout)
    assert list(served) == list(alone)  # the same blocks in the same order
    assert without_times(served) == without_times(alone)  # the same parameters, BVH, rays and counters
    for mine, theirs in zip(served["trace"]["views"], alone["trace"]["views"]):  # rays of one render
        for kind in ("primary", "secondary"):
            assert (mine[kind]["rays"] // mine["renders_per_sample"]
                    == theirs[kind]["rays"] // theirs["renders_per_sample"] > 0)
    assert len(served["trace"]["interference"]["wall_ms"]) == served["trace"]["repeat"] == 3
    assert len(served["trace"]["primary"]["mrps_per_repeat"]) == 3


def test_a_bad_request_is_answered_with_a_clear_error_and_the_process_goes_on(wbvh, scene):
    replies = serve(wbvh, [
        {"request": "prepare", "run": "a", "arguments": arguments(scene, "--arity", "5")},
        {"request": "prepare", "run": "b", "arguments": ["--views", str(scene[1])]},
        "not an object",
        {"request": "jump", "run": "a"},
        {"request": "sample", "run": "nobody"},
        {"request": "finish", "run": "nobody"},
        {"request": "prepare", "run": "c", "arguments": arguments(scene, "--arity", "2")},
        {"request": "finish", "run": "c"},
        {"request": "sample", "run": "c"},
        {"request": "prepare", "run": "c", "arguments": arguments(scene, "--arity", "2")},
        {"request": "finish", "run": "c"},
        {"request": "prepare", "run": "d", "arguments": arguments(scene, "--arity", "2")},
        {"request": "drop", "run": "d"},
        {"request": "sample", "run": "d"},
        {"request": "quit"}])
    assert [reply["ok"] for reply in replies] == [False, False, False, False, False, False, True, False, True, False,
                                                  True, True, True, False]
    assert "--arity" in replies[0]["error"] and replies[0]["exit_code"] == 1
    assert "--scene is required" in replies[1]["error"] and replies[1]["exit_code"] == 2
    assert "request" in replies[2]["error"]
    assert "unknown request \"jump\"" in replies[3]["error"]
    assert "no prepared run \"nobody\"" in replies[4]["error"]
    assert "no timed sample" in replies[7]["error"]  # finish before any sample: nothing to report, still prepared
    assert "prepared already" in replies[9]["error"]
    assert replies[10]["document"]["trace"]["repeat"] == 1
    assert "no prepared run \"d\"" in replies[13]["error"]  # dropped: gone


def test_renders_per_sample_given_at_prepare_fix_every_view_s_samples(wbvh, scene):
    replies = serve(wbvh, [
        {"request": "prepare", "run": "judged", "arguments": arguments(scene, "--arity", "4")},
        {"request": "prepare", "run": "fixed", "arguments": arguments(scene, "--arity", "4"),
         "renders_per_sample": [3, 2]},
        {"request": "prepare", "run": "short", "arguments": arguments(scene, "--arity", "4"), "renders_per_sample": [3]},
        {"request": "prepare", "run": "zero", "arguments": arguments(scene, "--arity", "4"),
         "renders_per_sample": [0, 1]},
        {"request": "sample", "run": "fixed"},
        {"request": "finish", "run": "fixed"},
        {"request": "quit"}])
    judged, fixed, short, zero, sample, finished = replies
    assert judged["ok"] and len(judged["renders_per_sample"]) == 2 and min(judged["renders_per_sample"]) >= 1
    assert fixed["ok"] and fixed["renders_per_sample"] == [3, 2]
    assert not short["ok"] and "1 renders per sample given for 2 views" in short["error"] and short["exit_code"] == 2
    assert not zero["ok"] and "renders_per_sample" in zero["error"] and zero["exit_code"] == 2
    assert [view["renders_per_sample"] for view in finished["document"]["trace"]["views"]] == [3, 2]
    one_render = [view["primary"]["rays"] // view["renders_per_sample"] for view in finished["document"]["trace"]["views"]]
    assert [view["primary"]["rays"] for view in finished["document"]["trace"]["views"]] == [3 * one_render[0],
                                                                                           2 * one_render[1]]
    assert sample["ok"]


def test_one_run_measured_in_two_processes_merges_into_the_document_of_one_run(wbvh, scene):
    """Rounds 0 and 2 in one serve process, 1 and 3 in another, the second given the
    first's renders: merged, the document `wbvh run --repeat 4` prints, samples in round order."""
    first = serve(wbvh, [{"request": "prepare", "run": "w4", "arguments": arguments(scene, "--arity", "4")},
                         {"request": "sample", "run": "w4"}, {"request": "sample", "run": "w4"},
                         {"request": "finish", "run": "w4"}, {"request": "quit"}])
    renders = first[0]["renders_per_sample"]
    second = serve(wbvh, [{"request": "prepare", "run": "w4", "arguments": arguments(scene, "--arity", "4"),
                           "renders_per_sample": renders},
                          {"request": "sample", "run": "w4"}, {"request": "sample", "run": "w4"},
                          {"request": "finish", "run": "w4"}, {"request": "quit"}])
    documents = [first[-1]["document"], second[-1]["document"]]
    merged = merged_document(documents, [[0, 2], [1, 3]])
    run = subprocess.run([str(wbvh), "--json", "run", *arguments(scene, "--arity", "4", "--repeat", "4")],
                         capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr
    alone = json.loads(run.stdout)
    assert list(merged) == list(alone) and without_times(merged) == without_times(alone)
    assert merged["trace"]["repeat"] == 4 == len(merged["trace"]["interference"]["wall_ms"])
    a, b = (document["trace"] for document in documents)
    for v, view in enumerate(merged["trace"]["views"]):
        for kind in ("primary", "secondary"):
            mine, theirs = a["views"][v][kind]["ms"], b["views"][v][kind]["ms"]
            assert view[kind]["ms"] == [mine[0], theirs[0], mine[1], theirs[1]]
    per_repeat = merged["trace"]["primary"]["mrps_per_repeat"]
    assert per_repeat == [a["primary"]["mrps_per_repeat"][0], b["primary"]["mrps_per_repeat"][0],
                          a["primary"]["mrps_per_repeat"][1], b["primary"]["mrps_per_repeat"][1]]
    assert merged["trace"]["primary"]["mrps"] == pytest.approx(float(np.median(per_repeat)))
    assert merged["trace"]["rays_issued"] == a["rays_issued"] + b["rays_issued"]
    assert merged["build"] == documents[0]["build"]  # the first process's build
    broken = json.loads(json.dumps(documents[1]))
    broken["trace"]["counters"]["primary"]["nodes_visited"] += 1
    with pytest.raises(ProcessesDisagree, match="trace.counters"):
        merged_document([documents[0], broken], [[0, 2], [1, 3]])
    with pytest.raises(ValueError, match="2 samples for 3 rounds"):
        merged_document(documents, [[0, 2, 4], [1, 3]])
