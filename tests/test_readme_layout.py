"""The README's layout section names every package, module and top-level folder that is in the tree."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _layout_block() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Layout", 1)[1]
    return section.split("```", 2)[1]


def test_every_pmodes_module_is_in_the_layout():
    block = _layout_block()
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", block))
    missing = []
    for path in sorted((ROOT / "src" / "pmodes").rglob("*.py")):
        if path.name != "__init__.py" and path.stem not in words:
            missing.append(path.relative_to(ROOT).as_posix())
    for path in sorted((ROOT / "src" / "pmodes").iterdir()):
        if path.is_dir() and (path / "__init__.py").exists() and f"{path.name}/" not in block:
            missing.append(path.relative_to(ROOT).as_posix() + "/")
    assert not missing, f"README layout misses {missing}"


def test_every_top_level_folder_is_in_the_layout():
    block = _layout_block()
    folders = [p.name for p in ROOT.iterdir() if p.is_dir() and not p.name.startswith(".")
               and p.name not in {"mlruns", "outputs", "multirun", "data", "build", "dist", "__pycache__"}
               and not p.name.endswith(".egg-info")]
    assert folders
    missing = [f for f in folders if f"{f}/" not in block]
    assert not missing, f"README layout misses {missing}"


def test_no_merge_conflict_markers_are_committed_in_docs_or_code():
    """A merge once committed README.md with its conflict markers; every text file of the tree is checked."""
    import subprocess

    out = subprocess.run(["git", "grep", "-n", "-E", "^(<<<<<<<|>>>>>>>) ", "--", ".", ":!*.ipynb"], cwd=ROOT,
                         capture_output=True, text=True)
    if out.returncode not in (0, 1):  # not a git checkout (an sdist): nothing to check
        return
    assert out.stdout == "", f"conflict markers:\n{out.stdout}"
