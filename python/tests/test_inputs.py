"""Inputs as a NumPy user has them: broadcasting and shapes, lists of dicts, DataFrames, and
the refusals of what is not a value of a key."""

import numpy as np
import pytest

import stickslip
from conftest import ROOT

FIGURES = [f["key"] for f in stickslip.figures()]


def rows_of(columns, shape):
    """The designs of a broadcast, one dict each, in C order (the independent way)."""
    arrays = {k: np.broadcast_to(np.asarray(v, dtype=object), shape).ravel() for k, v in columns.items()}
    return [{k: a[i] for k, a in arrays.items()} for i in range(int(np.prod(shape)))]


def assert_same(ours, theirs, shape):
    for key in FIGURES + ["settled", "settle_periods"]:
        assert ours[key].shape == shape, key
        assert np.array_equal(ours[key].ravel(), np.asarray(theirs[key]).ravel(), equal_nan=True), key
    assert ours["error"].shape == shape and list(ours["error"].ravel()) == list(theirs["error"].ravel())


def test_a_scalar_design_gives_zero_dimensional_arrays():
    r = stickslip.evaluate({"frequency": 9306.0, "phase": "0.35pi"})
    assert all(r[k].shape == () for k in FIGURES + ["error", "settled"])
    assert float(r["mean_velocity"]) == stickslip.simulate()["mean_velocity"]


def test_one_dimensional_columns_keep_their_length():
    f = np.linspace(5e3, 2e4, 7)
    r = stickslip.evaluate({"frequency": f, "amplitude": 100})
    assert_same(r, stickslip.evaluate([{"frequency": x, "amplitude": 100} for x in f]), (7,))


def test_meshgrid_arrays_give_results_of_their_shape():
    F, P = np.meshgrid(np.linspace(5e3, 2e4, 4), np.linspace(0.2, 0.5, 3) * np.pi)
    r = stickslip.evaluate({"frequency": F, "phase": P})
    assert_same(r, stickslip.evaluate(rows_of({"frequency": F, "phase": P}, (3, 4))), (3, 4))


def test_mixed_shapes_broadcast_as_numpy_does():
    columns = {
        "frequency": np.array([[6e3], [9e3], [12e3]]),  # (3, 1)
        "amplitude": [40.0, 100.0],  # (2,)
        "phase": "0.35pi",  # a scalar with a unit
        "friction_coefficient": np.float32(0.5),  # a NumPy scalar
    }
    r = stickslip.evaluate(columns)
    assert_same(r, stickslip.evaluate(rows_of(columns, (3, 2))), (3, 2))


def test_columns_of_strings_with_units_broadcast_too():
    r = stickslip.evaluate({"frequency": ["9.306 kHz", "11 kHz"], "amplitude": np.array([[80], [100]])})
    assert r["mean_velocity"].shape == (2, 2)
    assert r["mean_velocity"][1, 0] == stickslip.simulate({"amplitude": 100})["mean_velocity"]


def test_an_empty_column_gives_empty_results():
    assert stickslip.evaluate({"frequency": np.zeros((0, 3))})["mean_power"].shape == (0, 3)


def test_a_list_of_dicts_gives_the_columns_results():
    rows = [{"frequency": 7e3}, {"frequency": "9.306 kHz", "amplitude": 80}, {}]
    r = stickslip.evaluate(rows)
    base = stickslip.preset("table4")
    columns = {"frequency": [7e3, 9306.0, 9306.0], "amplitude": [base["amplitude"], 80, base["amplitude"]]}
    assert_same(r, stickslip.evaluate(columns), (3,))
    with pytest.raises(ValueError, match=r"row 1: .*`frequency` must lie in"):
        stickslip.evaluate([{"frequency": 7e3}, {"frequency": 1.0}])


def test_a_dataframe_in_gives_a_dataframe_out():
    pd = pytest.importorskip("pandas")
    df = pd.DataFrame({"frequency": [7e3, 9306.0, 12e3], "amplitude": [80.0, 100.0, 120.0]},
                      index=pd.Index(["a", "b", "c"], name="run"))
    out = stickslip.evaluate(df)
    assert isinstance(out, pd.DataFrame) and list(out.index) == ["a", "b", "c"]
    columns = stickslip.evaluate({k: df[k].to_numpy() for k in df.columns})
    for key in FIGURES:
        assert np.array_equal(out[key].to_numpy(), columns[key], equal_nan=True), key
    # and back: the designs of a frame of results' inputs evaluate the same
    again = stickslip.evaluate(pd.concat([df, out[["mean_velocity"]]], axis=1)[["frequency", "amplitude"]])
    assert again.equals(out)


def test_refusals_name_the_key():
    cases = [
        ({"frequency": np.array([9e3 + 1j, 1e4])}, TypeError, "`frequency` must hold real numbers, got complex"),
        ({"frequency": 9e3 + 0j}, TypeError, "`frequency` .* got a complex number"),
        ({"phase": True}, TypeError, "`phase` .* got a bool"),
        ({"phase": np.bool_(True)}, TypeError, "`phase` .* got a bool"),
        ({"phase": np.array([True, False])}, TypeError, "`phase` must hold .* got bools"),
        ({"phase": None}, TypeError, "`phase` must be a number.* got NoneType"),
        ({"phase": [[0.1, 0.2], [0.3]]}, ValueError, "`phase`: not an array of one shape"),
        ({"phase": "0.35 kg"}, ValueError, "`phase`.*rad"),
        ([{"phase": True}], TypeError, "`phase` .* got a bool"),
    ]
    for designs, error, message in cases:
        with pytest.raises(error, match=message):
            stickslip.evaluate(designs)
    with pytest.raises(TypeError, match="`amplitude` .* got a bool"):
        stickslip.simulate({"amplitude": True})
    with pytest.raises(TypeError, match="`amplitude` .* got a bool"):
        stickslip.evaluate({"frequency": 9e3}, base={"amplitude": False})
    with pytest.raises(TypeError, match="designs must be a dict"):
        stickslip.evaluate(42)


def test_sweep_refuses_what_the_command_line_refuses():
    with pytest.raises(ValueError, match=r"sweep key `population`: only \[robot\] and \[drive\] keys"):
        stickslip.sweep("population", [10, 20])
    with pytest.raises(ValueError, match="unknown key `frequncy`"):
        stickslip.sweep("frequncy", [1e4])


def test_a_missing_preset_file_is_file_not_found():
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        stickslip.load_preset("nope.toml")
    with pytest.raises(FileNotFoundError, match="nope.csv"):
        stickslip.fit("nope.csv", ["friction_coefficient"])


def test_fit_takes_columns_as_the_csv_they_make():
    text = (ROOT / "docs" / "fit-example.csv").read_text()
    header, *lines = text.strip().splitlines()
    cells = [[float(x) for x in line.split(",")] for line in lines]
    columns = {k: np.array([row[i] for row in cells]) for i, k in enumerate(header.split(","))}
    base = stickslip.load_preset(str(ROOT / "presets" / "prototype.toml"))
    kwargs = dict(free=["friction_coefficient"], base=base, max_evaluations=300)
    from_text = stickslip.fit(text, **kwargs)
    assert stickslip.fit(columns, **kwargs) == from_text
    pd = pytest.importorskip("pandas")
    assert stickslip.fit(pd.DataFrame(columns), **kwargs) == from_text


def test_fit_max_evaluations_stops_the_search_as_the_command_line_does():
    data = ROOT / "docs" / "fit-example.csv"
    with pytest.raises(ValueError, match="max_evaluations 3: a fit needs at least"):
        stickslip.fit(data, ["friction_coefficient"], max_evaluations=3)
    r = stickslip.fit(data, ["friction_coefficient", "damping"], max_evaluations=400)
    assert r["evaluations"] <= 400 and r["converged"] is False


ODD_INPUTS = [
    lambda: stickslip.evaluate({"frequency": object()}),
    lambda: stickslip.evaluate({"frequency": {"a": 1}}),
    lambda: stickslip.evaluate({1: 2.0}),
    lambda: stickslip.evaluate({"frequency": np.array(["x", "y"])}),
    lambda: stickslip.evaluate({"frequency": np.array([1e4], dtype="datetime64[s]")}),
    lambda: stickslip.evaluate({"frequency": float("nan")}),
    lambda: stickslip.evaluate({"frequency": [[1e4, 2e4]] * 2, "phase": [1.0, 2.0, 3.0]}),
    lambda: stickslip.evaluate([{"frequency": 1e4}, 3]),
    lambda: stickslip.simulate({"frequency": "1e400 Hz"}),
    lambda: stickslip.trace(duration=float("nan")),
    lambda: stickslip.trace(start="moving"),
    lambda: stickslip.optimize(population=2**63, generations=1),
    lambda: stickslip.optimize(population=-1),
    lambda: stickslip.optimize(study=3),
    lambda: stickslip.optimize(study={"variables": {"frequency": (2e4, 5e3)}}),
    lambda: stickslip.fit("a,b\n1,2\n", ["friction_coefficient"]),
    lambda: stickslip.fit({"frequency": [1e4, 2e4], "mean_velocity": [1.0]}, ["damping"]),
    lambda: stickslip.fit(3.0, ["damping"]),
    lambda: stickslip.load_preset(str(ROOT)),
    lambda: stickslip.preset("table9"),
]


@pytest.mark.parametrize("call", ODD_INPUTS)
def test_odd_input_is_refused_with_an_error_not_a_panic(call):
    with pytest.raises((TypeError, ValueError, OverflowError, OSError)):
        call()


def test_values_the_engine_takes_whole_pass_through_as_one_value(monkeypatch):
    """A key whose value is a list (the drive's harmonics, as pairs) is one value per design:
    the engine's parser decides, so broadcasting never splits such a list into numbers."""
    assert stickslip._core._takes_whole("frequency", "9.306 kHz")
    assert not stickslip._core._takes_whole("frequency", [9e3, 1e4])
    assert not stickslip._core._takes_whole("frequency", [[0, 1], [0.1, 0]])
    pairs = lambda v: isinstance(v, list) and all(isinstance(p, list) and len(p) == 2 for p in v)
    monkeypatch.setattr(stickslip._core, "_takes_whole", lambda key, v: key == "shape" and pairs(v))
    one = [[0, 1], [0.1, 0]]
    scalars, columns = stickslip._split({"shape": one, "frequency": [9e3, 1e4]})
    assert scalars == {"shape": one} and list(columns) == ["frequency"]
    scalars, columns = stickslip._split({"shape": [one, [[0, 2]]]})
    assert scalars == {} and columns["shape"].shape == (2,)
    assert columns["shape"][0] == one and columns["shape"][1] == [[0, 2]]
    assert stickslip._flat(columns["shape"], (2,)) == [one, [[0, 2]]]
