"""Checks of trace.dispatch shared by the tests that run both kernels."""


def assert_participating_workgroups_consistent(dispatch, admitted=None):
    """trace.dispatch's participating workgroups: at least one per launch with rays, at most those
    launched (or `admitted`), and between the participating subgroups' count divided by the
    subgroups per workgroup and that count itself."""
    groups, subgroups = dispatch["participating_workgroups"], dispatch["participating_subgroups"]
    per_workgroup = dispatch["launched_subgroups"] // dispatch["workgroups"]
    assert groups["launches"] == subgroups["launches"] >= 1, dispatch
    assert 1 <= groups["min"] <= groups["max"] <= (admitted or dispatch["workgroups"]), dispatch
    assert groups["max"] <= subgroups["max"] <= groups["max"] * per_workgroup, dispatch
    assert groups["min"] <= subgroups["min"] <= groups["min"] * per_workgroup, dispatch
