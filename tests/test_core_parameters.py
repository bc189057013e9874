"""The harness's reading of the core's parameter table: flags in the core's spelling,
reals exactly, constraints evaluated without running arbitrary code."""
import pytest

from harness.core_parameters import CONSTRAINTS, CORE_PARAMETERS, Constraint, wbvh_flags


def test_flags_are_the_ones_the_command_takes_in_table_order():
    values = {"arity": 8, "ct": 0.1, "workgroup": "16x4", "repeat": 3, "counters": True, "backend": "ray_query"}
    assert wbvh_flags(values, "run") == ["--arity", "8", "--ct", "0.1", "--workgroup", "16x4", "--backend",
                                         "ray_query", "--repeat", "3", "--counters"]
    # verify checks the run's backend (ours or the driver's) against Embree; it renders once, uncounted.
    assert wbvh_flags(values, "verify") == ["--arity", "8", "--ct", "0.1", "--workgroup", "16x4", "--backend",
                                            "ray_query"]
    assert wbvh_flags({"counters": False}, "run") == []


def test_an_unknown_parameter_is_refused():
    with pytest.raises(KeyError, match="stack_depth"):
        wbvh_flags({"stack_depth": 3}, "run")


def test_the_launches_constraint_bounds_samples_times_bounces():
    launches = next(constraint for constraint in CONSTRAINTS if constraint.name == "launches")
    assert launches.holds({"spp": 1024, "bounces": 1023})
    assert not launches.holds({"spp": 1024, "bounces": 1024})


def test_a_rule_is_arithmetic_only():
    with pytest.raises(ValueError, match="may not contain"):
        Constraint("evil", "__import__('os').getpid() > 0", "").holds({})


def test_the_defaults_are_the_cores():
    assert CORE_PARAMETERS["arity"].default == 4 and CORE_PARAMETERS["workgroup"].default == "32x2"
    assert CORE_PARAMETERS["ploc_radius"].maximum == 64
