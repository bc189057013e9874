"""One run's document from the documents of the serve processes it was measured in
(harness.rounds: a round set prepares its runs in several processes, each taking its share
of the rounds). The samples are the processes' together, in the order of their rounds, and
the figures the core derives from its samples are derived again as it does
(docs/json.md: `trace.<kind>.mrps` the median of `mrps_per_repeat`, `trace.repeat` the
samples taken, `rays_issued` and `rays_finished` their sums); everything else is the first
process's (its build, pipelines, dispatch and clock check). What a deterministic run makes
the same in every process (the scene, the BVH's statistics, the rays of a sample, the
counters) must be: a difference is an error, naming the field.
"""

from __future__ import annotations

import copy
from typing import Any, Sequence

import numpy as np

from harness.core_output import RAY_KINDS

# Per-sample lists of the trace block's views (per ray kind, and of the view) and of its interference.
VIEW_KIND_SAMPLES = ("ms", "mrps")
VIEW_SAMPLES = ("total_ms",)
INTERFERENCE_SAMPLES = ("wall_ms", "process_cpu_ms", "steal_ms", "steal_share")
# Fields every process must agree on, by path.
SAME_EVERYWHERE = (("scene",), ("build", "stats"), ("trace", "counters"), ("trace", "interference", "cpus"))


class ProcessesDisagree(ValueError):
    """The processes' documents of one run differ where a deterministic run cannot."""


def merged_document(documents: Sequence[dict[str, Any]], rounds: Sequence[Sequence[int]]) -> dict[str, Any]:
    """documents: one run's finish documents, one per process; rounds: the round of each of
    that document's samples. The result's samples are in increasing round order."""
    if len(documents) != len(rounds) or not documents:
        raise ValueError(f"{len(documents)} documents for {len(rounds)} lists of rounds")
    for document, its_rounds in zip(documents, rounds):
        if document["trace"]["repeat"] != len(its_rounds):
            raise ValueError(f"a document of {document['trace']['repeat']} samples for {len(its_rounds)} rounds")
    if len(documents) == 1:
        return documents[0]
    for path in SAME_EVERYWHERE:
        values = [_at(document, path) for document in documents]
        if any(value != values[0] for value in values[1:]):
            raise ProcessesDisagree(f"{'.'.join(path)} differs between the serve processes of one run")
    order = np.argsort(np.concatenate([np.asarray(r, dtype=np.int64) for r in rounds]), kind="stable")

    def joined(lists: Sequence[list]) -> list:
        pooled = [x for values in lists for x in values]
        return [pooled[i] for i in order]

    merged = copy.deepcopy(documents[0])
    trace = merged["trace"]
    traces = [document["trace"] for document in documents]
    for v, view in enumerate(trace["views"]):
        theirs = [t["views"][v] for t in traces]
        if any(other["view"] != view["view"] or other["renders_per_sample"] != view["renders_per_sample"]
               for other in theirs):
            raise ProcessesDisagree(f"view {view['view']!r}: the serve processes rendered it differently "
                                    "(view or renders_per_sample)")
        for kind in RAY_KINDS:
            if kind not in view:
                continue
            if any(other[kind]["rays"] != view[kind]["rays"] for other in theirs):
                raise ProcessesDisagree(f"view {view['view']!r}: {kind} rays differ between the serve processes")
            for field in VIEW_KIND_SAMPLES:
                view[kind][field] = joined([other[kind][field] for other in theirs])
        for field in VIEW_SAMPLES:
            view[field] = joined([other[field] for other in theirs])
        if "timestamps_ms" in view:
            for kind in view["timestamps_ms"]:
                view["timestamps_ms"][kind] = joined([other["timestamps_ms"][kind] for other in theirs])
    for kind in RAY_KINDS:
        per_repeat = joined([t[kind]["mrps_per_repeat"] for t in traces])
        trace[kind]["mrps_per_repeat"] = per_repeat
        trace[kind]["mrps"] = float(np.median(per_repeat)) if all(x is not None for x in per_repeat) else None
    for field in INTERFERENCE_SAMPLES:
        trace["interference"][field] = joined([t["interference"][field] for t in traces])
    trace["repeat"] = sum(t["repeat"] for t in traces)
    trace["rays_issued"] = sum(t["rays_issued"] for t in traces)
    trace["rays_finished"] = sum(t["rays_finished"] for t in traces)
    trace["images_identical_across_repeats"] = all(t["images_identical_across_repeats"] for t in traces)
    return merged


def _at(document: dict[str, Any], path: Sequence[str]) -> Any:
    for key in path:
        document = document.get(key) if isinstance(document, dict) else None
    return document
