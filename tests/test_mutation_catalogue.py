"""The mutation catalogue and its runner (mutation/): cheap checks that the catalogue
still describes the sources, and that applying a mutation changes exactly its snippet.
(The mutation run itself is `make mutate`: minutes per mutation, not part of the suite.)"""

import py_compile
import zipfile
from pathlib import Path

import pytest

from mutation import catalogue, run
from mutation.catalogue import CATALOGUE, PINS, STALE, TESTS, CatalogueError, Mutation

ROOT = Path(__file__).resolve().parent.parent


def test_every_snippet_occurs_exactly_once_in_the_current_sources():
    """A mutation whose snippet moved on must be an error, not a silent skip: this
    fails as soon as a source edit breaks a snippet (then update the catalogue)."""
    assert catalogue.check(ROOT) == []


def test_the_catalogue_covers_every_physics_package():
    names = [m.name for m in CATALOGUE]
    assert len(set(names)) == len(names)
    per = {}
    for m in CATALOGUE:
        per[m.package] = per.get(m.package, 0) + 1
        assert m.old != m.new and m.bug, m.name
        assert m.package in TESTS, m.name
    assert set(per) == {"sp_ehsa", "battery", "vehicle", "road", "numerics"}
    assert len(CATALOGUE) >= 25 and min(per.values()) >= 2


def test_selected_pinned_and_stale_tests_exist():
    """Every test file of the mapping exists and every named test is defined there
    (a renamed test would otherwise drop out of the pin/staleness lists unnoticed)."""
    for files in TESTS.values():
        for f in files:
            assert (ROOT / "tests" / f).is_file(), f
    for nodeid in PINS + STALE:
        path, func = nodeid.split("::")
        assert f"def {func}(" in (ROOT / path).read_text(), nodeid


def test_each_package_rebuilds_the_fmus_that_ship_it():
    """catalogue.MODELS (read from the slaves' own ``PACKAGES`` declarations, as the
    build reads them) names exactly the committed FMUs whose resources hold the
    package, and every package the catalogue mutates is shipped by one at least."""
    from harness.build import FMUS, declared_packages
    shipped = {}
    for fmu in sorted(FMUS.glob("*.fmu")):
        model = fmu.stem
        # resources/<model>_<digest>/<package>/<module>.py: the versioned physics tree
        for n in zipfile.ZipFile(fmu).namelist():
            parts = n.split("/")
            if len(parts) == 4 and parts[0] == "resources" and parts[1].startswith(f"{model.lower()}_"):
                shipped.setdefault(parts[2], set()).add(model)
        assert declared_packages(ROOT / "fmu_src" / f"{model}.py")[0] == catalogue.SLAVE_PACKAGE[model]
    for package, models in catalogue.MODELS.items():
        assert models and set(models) == shipped[package], package
    assert set(shipped) - {"fmi"} == set(catalogue.MODELS)
    assert {m.package for m in CATALOGUE} <= set(catalogue.MODELS)


def _copy(tmp_path):
    return run.scratch_copy(tmp_path / "p", ROOT)


@pytest.mark.parametrize("m", CATALOGUE, ids=lambda m: m.name)
def test_a_mutation_changes_only_its_snippet_and_still_compiles(m, tmp_path):
    src = ROOT / m.path
    dest = tmp_path / Path(m.path).name
    dest.write_text(m.apply_to(src.read_text()))
    before, after = src.read_text(), dest.read_text()
    i = before.index(m.old)
    assert after == before[:i] + m.new + before[i + len(m.old):]
    py_compile.compile(str(dest), doraise=True)


def test_apply_on_a_scratch_copy_touches_one_file(tmp_path):
    where = _copy(tmp_path)
    m = CATALOGUE[0]
    files = {p: p.read_bytes() for p in where.rglob("*") if p.is_file()}
    m.apply(where)
    changed = [p for p, b in files.items() if p.read_bytes() != b]
    assert changed == [where / m.path]
    assert (ROOT / m.path).read_text().count(m.old) == 1     # the project itself untouched


def test_a_snippet_that_does_not_match_once_is_an_error(tmp_path):
    (tmp_path / "f.py").write_text("a = 1\nb = 1\n")
    with pytest.raises(CatalogueError, match="no longer occurs"):
        Mutation("x", "f.py", "c = 1", "c = 2", "bug").apply(tmp_path)
    with pytest.raises(CatalogueError, match="occurs 2 times"):
        Mutation("x", "f.py", " = 1", " = 2", "bug").apply(tmp_path)
    with pytest.raises(CatalogueError, match="does not exist"):
        Mutation("x", "g.py", "a", "b", "bug").apply(tmp_path)
    assert (tmp_path / "f.py").read_text() == "a = 1\nb = 1\n"


def test_only_selects_by_name_and_refuses_an_unknown_name():
    assert [m.name for m in catalogue.by_name(["battery-soc"])] == ["battery-soc-integrates-charge-path-current"]
    with pytest.raises(CatalogueError):
        catalogue.by_name(["no-such-mutation"])
    assert run.main(["--only", "no-such-mutation"]) == 2


def test_selection_leaves_out_stale_tests_and_runs_pins_apart():
    files, drop, pins = run.selection("sp_ehsa", ["tests/test_fmi.py::test_interface_contract"])
    assert files == [f"tests/{f}" for f in TESTS["sp_ehsa"]]
    assert "tests/test_fmi.py::test_interface_contract" in drop
    assert "tests/test_fmi.py::test_build_is_reproducible_and_fmus_are_fresh" in drop
    assert set(pins) <= set(drop) and "tests/test_bench.py::test_regenerate_reproduces_shipped_record" in pins


def test_junit_node_ids():
    assert run._nodeid({"classname": "tests.test_road", "name": "test_flat[1]"}) == "tests/test_road.py::test_flat[1]"
    assert run._nodeid({"classname": "tests.test_x.TestA", "name": "test_b"}) == "tests/test_x.py::TestA::test_b"
