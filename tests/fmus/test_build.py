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
