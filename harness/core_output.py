"""What the harness reads of `wbvh run --json`, by the names of its schema
(docs/schemas/run.schema.json); a test checks every path named here against it.

The store flattens the blocks of a run's document into columns (device.name becomes
device_name); each view's measurement of a ray kind becomes a row of its own. The report
and the regression check read the columns named here.
"""

from __future__ import annotations

SCHEMA_VERSION = "schema_version"
SUPPORTED_SCHEMA_VERSION = 1
# The blocks the store flattens into BLOCK_KEY columns.
DEVICE, SCENE, BUILD, TRACE, PIPELINE = "device", "scene", "build", "trace", "pipeline"
BLOCKS = (DEVICE, SCENE, BUILD, TRACE, PIPELINE)
# Every compute pipeline's creation time (a list of objects): one JSON text column.
PIPELINE_COMPILE = "pipeline_compile"
# Inside trace: one entry per view (named by VIEW), with each ray kind's rays and the
# samples of every repetition; the counters of a ray kind (totals over the views); the
# images written.
VIEWS, VIEW, COUNTERS, IMAGES = "views", "view", "counters", "images"
RAY_KINDS = ("primary", "secondary")
RAYS = "rays"
RENDERS_PER_SAMPLE = "renders_per_sample"
INTERFERENCE = "interference"  # trace.interference: wall, process CPU and stolen time per sample
SAMPLES = ("ms", "mrps")


class CoreColumn(str):
    """A results column that holds a field of `wbvh run --json`: the column's name, with
    the field's JSON path ("[]": every item of an array; "{ray_kind}": each of RAY_KINDS)."""

    path: str

    def __new__(cls, path: str, column: str | None = None) -> "CoreColumn":
        self = super().__new__(cls, column or path.replace(".", "_"))
        self.path = path
        return self

    def paths(self) -> list[str]:
        return [self.path.format(ray_kind=kind) for kind in RAY_KINDS] if "{ray_kind}" in self.path else [self.path]


DEVICE_NAME = CoreColumn("device.name")
DEVICE_TYPE = CoreColumn("device.type")
DEVICE_DRIVER = CoreColumn("device.driver")
DEVICE_DRIVER_INFO = CoreColumn("device.driver_info")
DEVICE_API_VERSION = CoreColumn("device.api_version")
SCENE_PATH = CoreColumn("scene.path")
SCENE_SHA256 = CoreColumn("scene.sha256")
SCENE_TRIANGLES = CoreColumn("scene.triangles")
BUILD_TOTAL_MS = CoreColumn("build.times_ms.total")
# The CWBVH's device encoding, a build stage of CWBVH runs only (absent, so NaN, elsewhere).
BUILD_CWBVH_ENCODE_MS = CoreColumn("build.times_ms.cwbvh_encode")
BUILD_STATS = CoreColumn("build.stats")  # the prefix of the build_stats_* columns
BUILD_CHILDREN_PER_NODE = CoreColumn("build.stats.avg_children_per_node")
BUILD_PRIMS_PER_LEAF = CoreColumn("build.stats.avg_prims_per_leaf")
PIPELINE_AVAILABLE = CoreColumn("pipeline.available")
PIPELINE_PIPELINES = CoreColumn("pipeline.pipelines")  # the prefix of a column per traversal shader
# A row's own: its view's rays of its ray kind in one render (a sample renders the view
# renders_per_sample times, so its rays are RAYS x VIEW_RENDERS), and each sample's times.
VIEW_RAYS = CoreColumn("trace.views[].{ray_kind}.rays", RAYS)
VIEW_RENDERS = CoreColumn(f"trace.views[].{RENDERS_PER_SAMPLE}", f"view_{RENDERS_PER_SAMPLE}")
VIEW_MS = CoreColumn("trace.views[].{ray_kind}.ms", "ms")
VIEW_MRPS = CoreColumn("trace.views[].{ray_kind}.mrps", "mrps")
VIEW_NAME = CoreColumn("trace.views[].view", VIEW)
COUNTERS_OF_KIND = CoreColumn("trace.counters.{ray_kind}", COUNTERS)  # the prefix of the counters_* columns
IMAGE_PATH = CoreColumn("trace.images", "image_path")  # one per view, in view order
# The shader clock against the timestamps (absent without a shader clock): false marks the run.
CLOCK_CHECK = "clock_check"
CLOCK_CHECK_OK = CoreColumn(f"{TRACE}.{CLOCK_CHECK}.ok")

COLUMNS = (DEVICE_NAME, DEVICE_TYPE, DEVICE_DRIVER, DEVICE_DRIVER_INFO, DEVICE_API_VERSION, SCENE_PATH, SCENE_SHA256,
           SCENE_TRIANGLES, BUILD_TOTAL_MS, BUILD_CWBVH_ENCODE_MS, BUILD_STATS, BUILD_CHILDREN_PER_NODE, BUILD_PRIMS_PER_LEAF,
           PIPELINE_AVAILABLE, PIPELINE_PIPELINES, VIEW_RAYS, VIEW_RENDERS, VIEW_MS, VIEW_MRPS, VIEW_NAME, COUNTERS_OF_KIND, IMAGE_PATH, CLOCK_CHECK_OK)
# Every path the store follows, for the test against the schema.
PATHS_READ = (SCHEMA_VERSION, *BLOCKS, PIPELINE_COMPILE, f"{TRACE}.{VIEWS}", f"{TRACE}.{COUNTERS}",
              f"{TRACE}.{IMAGES}",
              *(path for column in COLUMNS for path in column.paths()))
