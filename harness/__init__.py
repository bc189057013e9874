"""widebvh harness: scenes, sweeps over the wbvh core, results and reports."""
