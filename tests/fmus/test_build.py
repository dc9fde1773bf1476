"""FMUs of different builds in one process: each must run its own slave code."""

from fuzzyride.cosim.fmu import FMUInstance
from fuzzyride.fmus import build


def test_fmus_of_two_builds_in_one_process_keep_their_own_code(fmus, tmp_path, monkeypatch):
    # another build: the plant script with another default bump duration
    source = build.SLAVES["QuarterCarPlant"]
    text = source.read_text()
    default = "self.bump_duration = _params.RoadBump().duration"
    assert default in text
    changed = tmp_path / source.name
    changed.write_text(text.replace(default, "self.bump_duration = 0.3"))
    monkeypatch.setitem(build.SLAVES, "QuarterCarPlant", changed)
    other = build.build_fmus(tmp_path / "other")
    assert build.fmu_core_name(other.plant) != build.fmu_core_name(fmus.plant)

    # the session's build is loaded first, then the other one, then the first again
    with FMUInstance(fmus.plant) as a, FMUInstance(other.plant) as b:
        assert a.get_real(["bump_duration"]) == [0.25]
        assert b.get_real(["bump_duration"]) == [0.3]
        with FMUInstance(fmus.plant) as c:
            assert c.get_real(["bump_duration"]) == [0.25]


def test_model_structure_declares_the_direct_feedthrough(fmus):
    """The plant's outputs depend on no input but road, the tire loads and the tire
    deflection on road_in (the
    controller's inputs, z1..z4 and F, on none); the controller's u on
    z1..z4 and F, F_cmd on z1..z4, h and the memberships on z1, z_c on none: a master sees
    no algebraic loop (plant -> controller -> plant goes through the plant's state)."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    def deps(path):
        md = read_model_description(str(path))
        return {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}

    plant = deps(fmus.plant)
    for name in ("road", "tire_force", "tire_load", "tire_deflection"):
        assert plant.pop(name) == ["road_in"]
    assert all(v == [] for v in plant.values()) and len(plant) == 9  # + stop_step_limit
    ctrl = deps(fmus.controller)
    assert ctrl["u"] == ctrl["step_limit"] == ["z1", "z2", "z3", "z4", "F"]
    assert ctrl["F_cmd"] == ctrl["dF_cmd"] == ["z1", "z2", "z3", "z4"]
    assert ctrl["h"] == ctrl["eta[1]"] == ctrl["eta[8]"] == ["z1"] and ctrl["zc"] == []
    assert validate_fmu(str(fmus.plant)) == [] and validate_fmu(str(fmus.controller)) == []
