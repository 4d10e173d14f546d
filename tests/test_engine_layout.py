"""Code layout of pmodes.engine: short functions, and one source of truth for the kernel's column indices."""

import ast
from pathlib import Path

import pytest

from pmodes.engine import fields

ENGINE = Path(fields.__file__).resolve().parent
MODULES = sorted(ENGINE.glob("*.py"))
MAX_FUNCTION_LINES = 120
GENERATED_PREFIXES = tuple(fields.COLUMN_PREFIXES)
VECTORS = ("inputs", "params", "out", "trace")


def _functions(tree):
    return [node for node in ast.walk(tree) if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_no_function_is_longer_than_120_lines(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    long = [f"{node.name} ({node.end_lineno - node.lineno + 1} lines, from line {node.lineno})"
            for node in _functions(tree) if node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"{path.name}: functions longer than {MAX_FUNCTION_LINES} lines: {', '.join(long)}"


def test_the_layout_check_sees_every_engine_module():
    names = {p.name for p in MODULES}
    assert {"cycle.py", "fields.py", "charge.py", "crank_angle.py", "elements.py", "exhaust.py"} <= names


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_column_constants_are_generated_not_written_by_hand(path):
    """No module assigns an ``O_*``, ``PAR_*``, ``INP_*`` or ``TR_*`` name itself: they come from fields."""
    tree = ast.parse(path.read_text(), filename=str(path))
    written = [target.id for node in ast.walk(tree) if isinstance(node, (ast.Assign, ast.AnnAssign))
               for target in (node.targets if isinstance(node, ast.Assign) else [node.target])
               if isinstance(target, ast.Name) and target.id.startswith(GENERATED_PREFIXES)]
    assert not written, f"{path.name} assigns {written}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_kernels_index_their_vectors_by_generated_name(path):
    """``params[23]``-style literal columns of the kernel vectors are not allowed (row 0 of a batch is)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    literal = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id in VECTORS:
            index = node.slice
            column = index.elts[-1] if isinstance(index, ast.Tuple) else index
            one_d = not isinstance(index, ast.Tuple) and node.value.id in ("params", "out")
            if (one_d or isinstance(index, ast.Tuple)) and isinstance(column, ast.Constant):
                literal.append(f"line {node.lineno}: {ast.unparse(node)}")
    assert not literal, f"{path.name}: " + "; ".join(literal)


@pytest.mark.parametrize("prefix, names", list(fields.COLUMN_PREFIXES.items()))
def test_generated_column_constants_match_their_fields(prefix, names):
    for i, name in enumerate(names):
        assert getattr(fields, prefix + name.upper()) == i, prefix + name
    generated = {k for k in vars(fields) if k.startswith(prefix) and k.isupper()}
    assert generated == {prefix + name.upper() for name in names}


def test_name_maps_and_lengths_follow_the_fields():
    assert fields.OUT == {name: i for i, name in enumerate(fields.OUTPUT_FIELDS)}
    assert fields.PAR == {name: i for i, name in enumerate(fields.PARAM_FIELDS)}
    assert fields.INP == {name: i for i, name in enumerate(fields.INPUT_FIELDS)}
    assert (fields.N_INPUTS, fields.N_PARAMS, fields.N_OUTPUTS, fields.N_TRACE) == (
        len(fields.INPUT_FIELDS), len(fields.PARAM_FIELDS), len(fields.OUTPUT_FIELDS), len(fields.TRACE_FIELDS))


def test_fuel_atoms_are_consecutive_parameters():
    """The kernel slices params[PAR_FUEL_C:PAR_FUEL_N + 1] as the fuel's C, H, O, N."""
    assert fields.PARAM_FIELDS[fields.PAR_FUEL_C:fields.PAR_FUEL_N + 1] == ("fuel_c", "fuel_h", "fuel_o", "fuel_n")


def test_cycle_re_exports_the_layout():
    from pmodes.engine import cycle

    for name in ("INPUT_FIELDS", "PARAM_FIELDS", "OUTPUT_FIELDS", "TRACE_FIELDS", "OUT", "PAR", "INP",
                 "N_INPUTS", "N_PARAMS", "N_OUTPUTS", "N_TRACE", "STATUS_OK", "COMBUSTION_SI", "COMBUSTION_CI"):
        assert getattr(cycle, name) is getattr(fields, name), name
