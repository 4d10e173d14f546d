"""Drive cycles, commutes and trace validation (pmodes.vehicle.cycles / commutes)."""

import numpy as np
import pytest

from pmodes.vehicle import (
    COMMUTE_NAMES,
    STANDARD_CYCLE_NAMES,
    DriveCycle,
    assemble_commute,
    available_cycles,
    load_commute,
    load_cycle,
    read_cycle_csv,
    read_dyno_trace_csv,
)

# Published figures (src/pmodes/data/drive_cycles/README.md "ref" column): duration s, distance km, max km/h.
PUBLISHED = {
    "udds": (1369, 11.99, 91.2),
    "ftp75": (1874, 17.77, 91.2),
    "hwfet": (765, 16.51, 96.4),
    "us06": (600, 12.89, 129.2),
    "la92": (1435, 15.80, 108.1),
    "nycc": (598, 1.90, 44.6),
    "hudds": (1060, 8.93, 93.3),
    "im240": (240, 3.15, 91.2),
    "nedc": (1180, 11.01, 120.0),
    "ece15": (195, 1.013, 50.0),
    "eudc": (400, 6.955, 120.0),
    "wltc3b": (1800, 23.27, 131.3),
    "wltc3a": (1800, 23.19, 131.3),
    "wltc2": (1800, 22.65, 123.1),
    "wltc1": (1611, 11.4, 64.4),
    "jp1015": (660, 4.16, 70.0),
    "artemis_urban": (993, 4.87, 57.7),
}


def test_all_21_standard_cycles_are_bundled_and_load_at_1hz():
    assert len(STANDARD_CYCLE_NAMES) == 21
    for name in STANDARD_CYCLE_NAMES:
        cycle = load_cycle(name)
        assert np.array_equal(cycle.time_s, np.arange(len(cycle)))
        assert cycle.speed_mps[0] == 0.0 and np.all(cycle.speed_mps >= 0.0)
    assert set(available_cycles()) == set(STANDARD_CYCLE_NAMES) | set(COMMUTE_NAMES)


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_cycle_matches_published_duration_distance_and_max_speed(name):
    duration_s, distance_km, vmax_kmh = PUBLISHED[name]
    cycle = load_cycle(name)
    assert cycle.duration_s == duration_s
    assert cycle.distance_km == pytest.approx(distance_km, rel=0.003)
    assert cycle.max_speed_kmh == pytest.approx(vmax_kmh, abs=0.06)


def test_udds_and_hwfet_headline_numbers():
    assert load_cycle("udds").distance_km == pytest.approx(11.99, abs=0.005)
    assert load_cycle("hwfet").distance_km == pytest.approx(16.51, abs=0.005)
    assert load_cycle("UDDS.csv") is load_cycle("udds")
    with pytest.raises(KeyError):
        load_cycle("no_such_cycle")


def test_bundled_attribution_files_present():
    from importlib import resources

    folder = resources.files("pmodes").joinpath("data", "drive_cycles")
    readme = folder.joinpath("README.md").read_text()
    licences = folder.joinpath("LICENSES.md").read_text()
    for text in ("Apache-2.0", "EUPL", "BSD-3-Clause", "ADVISOR"):
        assert text in readme and text in licences


# ------------------------------------------------------------------------------------------- commutes


def test_sixteen_commutes_of_exactly_1500_s_starting_and_ending_at_rest():
    assert len(COMMUTE_NAMES) == 16 and len(set(COMMUTE_NAMES)) == 16
    for name in COMMUTE_NAMES:
        commute = load_cycle(name)  # load_cycle accepts commute names
        assert isinstance(commute, DriveCycle)
        assert commute.duration_s == 1500.0 and len(commute) == 1501
        assert np.array_equal(commute.time_s, np.arange(1501.0))
        assert commute.speed_mps[0] == 0.0 and commute.speed_mps[-1] == 0.0


def test_commutes_are_continuous_real_cycle_material():
    """Every second-to-second speed change also occurs in the source cycles (joins add no jumps)."""
    max_step = max(np.abs(np.diff(load_cycle(n).speed_mps)).max() for n in STANDARD_CYCLE_NAMES)
    for name in COMMUTE_NAMES:
        commute = load_commute(name)
        assert np.abs(np.diff(commute.speed_mps)).max() <= max_step
        pad = sum(end for kind, _, end in commute.segments if kind == "idle")
        assert pad <= 150


def test_commutes_are_reproducible():
    first = [load_commute(n).speed_mps.copy() for n in COMMUTE_NAMES]
    second = [load_commute(n).speed_mps for n in COMMUTE_NAMES]
    assert all(np.array_equal(a, b) for a, b in zip(first, second))
    assert len({a.tobytes() for a in first}) == 16  # all different


def test_commute_mixes_are_ordered_by_mean_speed():
    by_mix = {}
    for name in COMMUTE_NAMES:
        commute = load_commute(name)
        assert name.startswith(commute.mix)
        by_mix.setdefault(commute.mix, []).append(commute.mean_speed_kmh)
    assert set(by_mix) == {"urban", "suburban", "highway"}
    assert max(by_mix["urban"]) < min(by_mix["suburban"])
    assert max(by_mix["suburban"]) < min(by_mix["highway"])


def test_assembly_snaps_to_standstill_trims_and_pads():
    hwfet = load_cycle("hwfet")
    # a bound in motion snaps forward to the end stop: HWFET [0, 400] -> [0, 763]
    commute = assemble_commute("t", [{"cycle": "hwfet", "end_s": 400}], length_s=800, max_pad_s=100)
    assert commute.segments[0] == ("hwfet", 0, 763)
    assert np.array_equal(commute.speed_mps[:766], hwfet.speed_mps)
    assert np.all(commute.speed_mps[766:] == 0.0) and len(commute) == 801
    # too long: trimmed at the last standstill at or before length_s, never in motion
    commute = assemble_commute("t", [{"cycle": "udds"}], length_s=1000, max_pad_s=100)
    assert commute.speed_mps[-1] == 0.0 and len(commute) == 1001
    with pytest.raises(ValueError, match="padding"):
        assemble_commute("t", [{"cycle": "ece15"}], length_s=1000, max_pad_s=100)


# ------------------------------------------------------------------------------------------- user CSVs


def _write(tmp_path, text, name="trace.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "body, field, row, value",
    [
        ("time_s,speed_mps\n0,0\n1,nan\n2,1\n", "speed_mps", 2, "nan"),
        ("time_s,speed_mps\n0,0\n1,2\n2,-0.5\n", "speed_mps", 3, "-0.5"),
        ("time_s,speed_mps\n0,0\n1,2\n1,3\n", "time_s", 3, "1.0"),
        ("time_s,speed_mps\n0,0\n2,2\n1,3\n", "time_s", 3, "1.0"),
        ("time_s,speed_mps\n0,0\n1,abc\n", "speed_mps", 2, "abc"),
    ],
)
def test_bad_speed_trace_names_file_field_row_value(tmp_path, body, field, row, value):
    path = _write(tmp_path, body)
    with pytest.raises(ValueError) as info:
        read_cycle_csv(path)
    message = str(info.value)
    assert str(path) in message and repr(field) in message and f"row {row}:" in message and value in message


def test_missing_column_is_named(tmp_path):
    path = _write(tmp_path, "time_s,velocity\n0,0\n1,1\n")
    with pytest.raises(ValueError, match=r"trace\.csv: field 'speed_mps', row header"):
        read_cycle_csv(path)


def test_user_trace_resampled_to_1hz(tmp_path):
    path = _write(tmp_path, "time_s,speed_mps\n10,0\n10.5,1\n12,4\n13.7,4\n")
    cycle = read_cycle_csv(path)
    assert np.array_equal(cycle.time_s, [0.0, 1.0, 2.0, 3.0])
    assert np.allclose(cycle.speed_mps, [0.0, 2.0, 4.0, 4.0])
    assert cycle.name == "trace"
    with pytest.raises(ValueError, match="1 Hz"):
        read_cycle_csv(path, resample=False)
    exact = read_cycle_csv(_write(tmp_path, "time_s,speed_mps\n0,0\n1,1.5\n2,0\n", "ok.csv"))
    assert np.array_equal(exact.speed_mps, [0.0, 1.5, 0.0])


def test_dyno_trace_reads_optional_columns_and_validates(tmp_path):
    path = _write(tmp_path, "time_s,rpm,fuel_flow_g_per_s,air_fuel_ratio\n0,800,0.2,14.7\n1,1500,0.9,14.5\n",
                  "dyno.csv")
    trace = read_dyno_trace_csv(path)
    assert np.array_equal(trace.engine_speed_rpm, [800.0, 1500.0])
    assert np.array_equal(trace.air_fuel_ratio, [14.7, 14.5]) and trace.inlet_pressure_pa is None
    bad = _write(tmp_path, "time_s,rpm,fuel_flow_g_per_s,inlet_pressure_pa\n0,800,0.2,1e5\n1,900,-1,1e5\n",
                 "bad.csv")
    with pytest.raises(ValueError, match=r"bad\.csv: field 'fuel_flow_g_per_s', row 2: value -1\.0"):
        read_dyno_trace_csv(bad)
    missing = _write(tmp_path, "time_s,rpm\n0,800\n1,900\n", "missing.csv")
    with pytest.raises(ValueError, match="fuel_flow_g_per_s"):
        read_dyno_trace_csv(missing)
