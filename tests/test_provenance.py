"""One provenance digest: which sources determine the numbers, docstrings and comments not counted, and the
caches and files that carry it (numba cache directory, dataset cache key, campaign HDF5 attributes)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from pmodes import provenance


@pytest.fixture
def package_copy(tmp_path, monkeypatch):
    """A copy of the pmodes sources that provenance reads instead of the installed ones."""
    root = tmp_path / "pmodes"
    shutil.copytree(provenance.PACKAGE_ROOT, root, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(provenance, "PACKAGE_ROOT", root)
    provenance.physics_digest.cache_clear()
    yield root
    provenance.physics_digest.cache_clear()


def _digest_after(edit):
    before = provenance.physics_digest()
    edit()
    provenance.physics_digest.cache_clear()
    return before, provenance.physics_digest()


def test_sources_cover_thermo_engine_vehicle_data_and_leave_out_command_lines():
    names = {p.relative_to(provenance.PACKAGE_ROOT).as_posix() for p in provenance.physics_sources()}
    assert {"thermo/equilibrium.py", "thermo/species.py", "engine/cycle.py", "vehicle/gearbox.py", "jit.py",
            "campaign/design.py", "data/commutes.toml", "data/drive_cycles/udds.csv"} <= names
    assert not any(n.endswith("cli.py") or n.endswith("plot.py") for n in names)
    assert not any(n.startswith("campaign/") and n not in ("campaign/cases.py", "campaign/design.py",
                                                          "campaign/config.py") for n in names)


def test_docstring_and_comment_edits_keep_the_digest(package_copy):
    path = package_copy / "thermo" / "equilibrium.py"
    text = path.read_text()
    first = text.index('"""') + 3

    def edit():
        path.write_text(text[:first] + "An edited docstring. " + text[first:] + "\n# a new comment\n")

    before, after = _digest_after(edit)
    assert before == after


def test_a_thermo_constant_change_changes_the_digest(package_copy):
    path = package_copy / "thermo" / "species.py"
    text = path.read_text()
    assert "R_J_PER_MOL_K = 8.314462618" in text
    before, after = _digest_after(lambda: path.write_text(text.replace("R_J_PER_MOL_K = 8.314462618",
                                                                        "R_J_PER_MOL_K = 8.3144626")))
    assert before != after


def test_a_command_line_edit_keeps_the_digest_and_a_data_edit_changes_it(package_copy):
    cli = package_copy / "engine" / "cli.py"
    before, after = _digest_after(lambda: cli.write_text(cli.read_text() + "\nX = 1\n"))
    assert before == after
    recipe = package_copy / "data" / "commutes.toml"
    text = recipe.read_text()
    before, after = _digest_after(lambda: recipe.write_text(text + "\n# a comment\n"))
    assert before == after
    before, after = _digest_after(lambda: recipe.write_text(text.replace('name = "urban_1"', 'name = "urban_one"')))
    assert before != after
    licence = package_copy / "data" / "drive_cycles" / "LICENSES.md"
    before, after = _digest_after(lambda: licence.write_text(licence.read_text() + "\nMore text.\n"))
    assert before == after


def test_dataset_key_ignores_a_docstring_edit_and_follows_the_physics(package_copy):
    from experiments import data
    from experiments.compose import compose_config

    cfg = compose_config()
    key = data.cache_key(cfg)[0]
    path = package_copy / "engine" / "emissions.py"
    text = path.read_text()
    first = text.index('"""') + 3
    path.write_text(text[:first] + "Docstring edit. " + text[first:])
    provenance.physics_digest.cache_clear()
    assert data.cache_key(cfg)[0] == key
    path.write_text(text.replace("import math", "import math\nEXTRA_CONSTANT = 1.0", 1))
    provenance.physics_digest.cache_clear()
    assert data.cache_key(cfg)[0] != key


def test_numba_cache_directory_is_keyed_by_the_physics_digest():
    from pmodes import jit

    if jit.CACHE_DIR is None:
        pytest.skip("numba caching is off in this environment (PMODES_NUMBA_CACHE=0 or NUMBA_CACHE_DIR set)")
    assert Path(jit.CACHE_DIR).name.endswith(provenance.physics_digest())


def test_campaign_files_carry_the_digest(tmp_path):
    import h5py
    from campaign_standin import driveline_standin

    from pmodes.campaign import build_dataset

    path = build_dataset("test-data-1a", tmp_path, executor="serial", limit=1, quiet=True,
                         simulate_fn=driveline_standin)
    with h5py.File(path) as f:
        assert f.attrs["pmodes_physics_digest"] == provenance.physics_digest()
    shards = list((tmp_path / "test-data-1a.parts").rglob("*.h5"))
    assert shards
    for shard in shards:
        with h5py.File(shard) as f:
            assert f.attrs["pmodes_physics_digest"] == provenance.physics_digest()
