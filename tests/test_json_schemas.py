"""The core's JSON output contract: every subcommand's `--json` document validates against
its schema in docs/schemas/, the schemas fail on a renamed or missing field, docs/json.md
names exactly the schemas' fields, the harness reads only fields the run schema has, and
the harness's copy of the parameter table is the core's."""
import copy
import json
import re
import subprocess
from pathlib import Path

import jsonschema
import pytest
import trimesh
from referencing import Registry, Resource

from harness import core_output
from harness.config.schema import METHOD_PARAMETERS
from harness.core_parameters import CORE_PARAMETERS, TABLE_FILE

REPO = Path(__file__).resolve().parent.parent
SCHEMAS = REPO / "docs" / "schemas"
COMMANDS = ("info", "scene", "build", "run", "verify", "selftest", "params")


def load_schemas() -> dict[str, dict]:
    return {path.name.removesuffix(".schema.json"): json.loads(path.read_text())
            for path in sorted(SCHEMAS.glob("*.schema.json"))}


def validator(command: str) -> jsonschema.Draft202012Validator:
    schemas = load_schemas()
    registry = Registry().with_resources(
        (schema["$id"], Resource.from_contents(schema)) for schema in schemas.values())
    return jsonschema.Draft202012Validator(schemas[command], registry=registry,
                                           format_checker=jsonschema.FormatChecker())


def problems(command: str, document: dict) -> list[str]:
    return [f"{'/'.join(map(str, error.absolute_path))}: {error.message}"
            for error in validator(command).iter_errors(document)]


def wbvh_json(wbvh: Path, *args) -> dict:
    result = subprocess.run([str(wbvh), "--json", *map(str, args)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A small sphere on a ground box, seen from two views."""
    mesh = trimesh.util.concatenate([trimesh.creation.icosphere(subdivisions=2),
                                     trimesh.creation.box(extents=[4, 0.1, 4]).apply_translation([0, -1.05, 0])])
    folder = tmp_path_factory.mktemp("schema_scene")
    path = folder / "scene.ply"
    mesh.export(path, encoding="binary")
    views = folder / "scene.views.json"
    views.write_text(json.dumps({"views": [
        {"name": "front", "position": [0, 0.5, 3.5], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 50.0},
        {"name": "above", "position": [0.3, 4, 0.2], "look_at": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 60.0}]}))
    return path, views


SMALL_RENDER = ["--resolution", "16x12", "--spp", "1", "--bounces", "2"]
# Runs take 1 ms samples: at the default 200 ms of traversal such a small image renders
# thousands of times per sample, each render waiting on its launches far longer than it traces.
SHORT_SAMPLES = ["--min-sample-ms", "1"]


@pytest.fixture(scope="module")
def outputs(wbvh, scene, tmp_path_factory):
    """One real document of each subcommand (run in several forms), from the built core."""
    path, views = scene
    images = tmp_path_factory.mktemp("schema_images")
    common = ["--scene", path, "--views", views, *SMALL_RENDER]
    run = ["run", *common, *SHORT_SAMPLES]
    return {
        "info": [wbvh_json(wbvh, "info")],
        "scene": [wbvh_json(wbvh, "scene", "--scene", path)],
        "build": [wbvh_json(wbvh, "build", "--scene", path, "--arity", 4),
                  wbvh_json(wbvh, "build", "--scene", path, "--builder", "lbvh", "--repeat", 2, "--check",
                            "--compare", "embree,binned-sah")],
        "run": [wbvh_json(wbvh, *run, "--repeat", 2, "--counters", "--image-dir", images, "--arity", 8,
                          "--traversal", "cwbvh"),
                wbvh_json(wbvh, *run, "--kernel", "single", "--nodes", "quantized", "--language", "slang"),
                wbvh_json(wbvh, *run, "--backend", "embree"),
                wbvh_json(wbvh, *run, "--backend", "ray_query", "--counters", "--build-repeat", 2)],
        "verify": [wbvh_json(wbvh, "verify", *common, "--arity", "2,8", "--kernel", "separated",
                             "--nodes", "full"),
                   wbvh_json(wbvh, "verify", *common, "--backend", "ray_query", "--kernel", "separated")],
        "selftest": [wbvh_json(wbvh, "selftest")],
    }


def test_there_is_a_schema_for_every_command_and_each_is_valid():
    schemas = load_schemas()
    assert set(schemas) == {*COMMANDS, "common"}
    for schema in schemas.values():
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"


@pytest.mark.parametrize("command", ["info", "scene", "build", "run", "verify", "selftest"])
def test_the_cores_output_matches_its_schema(outputs, command):
    for document in outputs[command]:
        assert problems(command, document) == []


def test_the_run_forms_cover_every_backend_and_the_optional_blocks(outputs):
    gpu, single, embree, ray_query = outputs["run"]
    assert "counters" in gpu["trace"] and "images" in gpu["trace"] and "cwbvh" in gpu["build"]
    assert "cwbvh" not in single["build"]
    # The CWBVH's device encoding is a build stage of its runs only, with no host wait of its own.
    assert gpu["build"]["host_syncs"]["cwbvh_encode"] == 0 and "cwbvh_encode" not in single["build"]["times_ms"]
    assert single["trace"]["kernel"] == "single" and single["trace"]["nodes"]["format"] == "quantized"
    assert embree["trace"]["backend"] == "embree" and "build" not in embree
    # The driver counts nothing: no counters block even when asked, rather than zeros.
    assert ray_query["trace"]["backend"] == "ray_query" and "counters" not in ray_query["trace"]
    assert "memory" in ray_query["build"] and "stats" not in ray_query["build"]
    assert outputs["verify"][1]["verify"]["backend"] == "ray_query"


def test_a_renamed_or_missing_field_fails(outputs):
    run = outputs["run"][0]
    renamed = copy.deepcopy(run)
    renamed["trace"]["views"][0]["primary"]["ray_count"] = renamed["trace"]["views"][0]["primary"].pop("rays")
    missing = copy.deepcopy(run)
    del missing["build"]["stats"]["sah_cost"]
    extra = copy.deepcopy(run)
    extra["device"]["gpu_name"] = "x"
    gpu_block_on_embree = copy.deepcopy(outputs["run"][2])
    gpu_block_on_embree["build"] = run["build"]
    counters_on_ray_query = copy.deepcopy(outputs["run"][3])
    counters_on_ray_query["trace"]["counters"] = run["trace"]["counters"]
    our_stats_on_ray_query = copy.deepcopy(outputs["run"][3])
    our_stats_on_ray_query["build"]["stats"] = run["build"]["stats"]
    for broken in (renamed, missing, extra, gpu_block_on_embree, counters_on_ray_query, our_stats_on_ray_query):
        assert problems("run", broken)
    build = copy.deepcopy(outputs["build"][1])
    build["build"]["times_ms"]["widening"] = build["build"]["times_ms"].pop("widen")
    assert problems("build", build)
    params = json.loads(TABLE_FILE.read_text())
    del params["parameters"][0]["flag"]
    assert problems("params", params)


def test_the_harness_copy_of_the_parameter_table_matches_its_schema():
    assert problems("params", json.loads(TABLE_FILE.read_text())) == []


def test_the_harness_copy_of_the_parameter_table_is_the_cores(wbvh):
    """Fails (rather than skips) while the core lacks `wbvh params`: the copy must be checked."""
    result = subprocess.run([str(wbvh), "--json", "params"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, f"wbvh --json params failed: {result.stderr.strip()}"
    core = json.loads(result.stdout)
    assert problems("params", core) == []
    assert core == json.loads(TABLE_FILE.read_text())


def test_the_method_parameters_are_the_build_and_trace_parameters_of_wbvh_run():
    assert set(METHOD_PARAMETERS) == {name for name, parameter in CORE_PARAMETERS.items()
                                      if parameter.stage in ("build", "trace") and "run" in parameter.commands}
    assert {"arity", "ct", "workgroup", "fetch_threshold"} <= set(METHOD_PARAMETERS)


def schema_node(schemas: dict[str, dict], node: dict, key: str) -> list[dict]:
    """The subschemas that describe the property key of objects matching node ("[]": the
    items of an array), through $ref, allOf, oneOf and if/then/else."""
    found = []
    for part in expanded(schemas, node):
        if key == "[]" and "items" in part:
            found.append(part["items"])
        elif key in part.get("properties", {}):
            found.append(part["properties"][key])
    return found


def expanded(schemas: dict[str, dict], node: dict) -> list[dict]:
    nodes = [node]
    if "$ref" in node:
        file, _, pointer = node["$ref"].partition("#")
        target = schemas[file.removesuffix(".schema.json")] if file else schemas["common"]
        for part in filter(None, pointer.split("/")):
            target = target[part]
        nodes += expanded(schemas, target)
    for combinator in ("allOf", "oneOf", "anyOf"):
        for member in node.get(combinator, []):
            nodes += expanded(schemas, member)
    for branch in ("then", "else"):
        if branch in node:
            nodes += expanded(schemas, node[branch])
    return nodes


def test_every_field_the_harness_reads_is_in_the_run_schema():
    schemas = load_schemas()
    for path in core_output.PATHS_READ:
        assert nodes_at(schemas, path), f"{path} is not in run.schema.json"


def nodes_at(schemas: dict[str, dict], path: str) -> list[dict]:
    nodes = [schemas["run"]]
    for key in re.findall(r"\[\]|[a-z_0-9]+", path):
        nodes = [found for node in nodes for found in schema_node(schemas, node, key)]
    return [part for node in nodes for part in expanded(schemas, node)]


def test_the_run_schema_allows_exactly_the_choices_of_the_parameter_table():
    schemas = load_schemas()
    for parameter in CORE_PARAMETERS.values():
        if parameter.type != "choice" or parameter.json_key is None:
            continue
        allowed = set()
        for node in nodes_at(schemas, parameter.json_key):
            allowed |= set(node.get("enum", [])) | ({node["const"]} if "const" in node else set())
        assert allowed == set(parameter.choices), parameter.json_key


def property_names(node) -> set[str]:
    names = set()
    if isinstance(node, dict):
        names |= set(node.get("properties", {}))
        for value in node.values():
            names |= property_names(value)
    elif isinstance(node, list):
        for value in node:
            names |= property_names(value)
    return names


def documented_keys(markdown: str) -> set[str]:
    """The lowercase names in the key column (the first) of json.md's key tables;
    upper-case words are placeholders (STAGE, SHADER)."""
    keys, in_table = set(), False
    for line in markdown.splitlines():
        if line.startswith("| key |"):
            in_table = True
        elif not line.startswith("|"):
            in_table = False
        elif in_table and not line.startswith("|---"):
            key_column = re.split(r"(?<!\\)\|", line)[1]
            keys |= set(re.findall(r"\b[a-z_][a-z0-9_]*\b", " ".join(re.findall(r"`([^`]*)`", key_column))))
    return keys


def test_json_md_names_exactly_the_fields_of_the_schemas():
    fields = property_names(load_schemas())
    documented = documented_keys((REPO / "docs" / "json.md").read_text())
    assert sorted(fields - documented) == [], "schema fields missing from docs/json.md"
    assert sorted(documented - fields) == [], "docs/json.md keys that no schema has"
