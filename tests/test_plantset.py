"""Plant sets: members converted once, labels, the nominal member (the user's or the set's median), parameter
uncertainty drawn reproducibly from ranges, and the TOML forms ``[plant] frd = [...]`` and ``[[plant.set]]``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import resetband as rb
from resetband.config import ConfigError, load_config
from resetband.plant import Plant

STAGE = rb.examples.stage()
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
REST = (EXAMPLES / "stage.toml").read_text().split("[controller]", 1)[1]


def mass(m: float) -> rb.StateSpace:
    return rb.tf([1.0], [m, 0.0, 0.0])


def test_members_are_converted_once_and_keep_their_labels() -> None:
    data = rb.FrequencyResponse(np.geomspace(1, 1e4, 50), mass(1.0).frequency_response(np.geomspace(1, 1e4, 50)))
    s = rb.PlantSet({"a": mass(1.0), "b": data})
    assert s.labels == ["a", "b"]
    assert all(isinstance(p, Plant) for p in s)
    assert s["b"].is_data
    assert not s["a"].is_data
    assert s["b"].source is data
    assert rb.PlantSet([mass(1.0), mass(2.0)]).labels == [0, 1]


def test_the_median_member_is_the_median_mass() -> None:
    # log |1 / (m (j w)^2)| = -log m - 2 log w: the element-wise median is the member with the median mass
    masses = [1.3, 0.8, 1.0, 1.2, 0.9]
    s = rb.PlantSet([mass(m) for m in masses])
    assert s.nominal_label == 2
    assert s.with_nominal(4).nominal is s[4]


def test_a_user_nominal_is_kept_and_an_unknown_label_is_refused() -> None:
    s = rb.PlantSet([mass(1.0), mass(2.0), mass(3.0)], labels=["x0", "x1", "x2"], nominal="x2")
    assert s.nominal is s["x2"]
    with pytest.raises(rb.InvalidParameterError, match="nominal"):
        rb.PlantSet([mass(1.0), mass(2.0)], labels=["a", "b"], nominal="c")


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (([],), {}, "at least one plant"),
        (([mass(1.0)], ["a", "b"]), {}, "one label per plant"),
        (([mass(1.0), mass(2.0)], ["a", "a"]), {}, "distinct"),
        (([mass(1.0), mass(2.0)], ["a", 1]), {}, "all strings or all integers"),
        (("tf",), {}, "sequence of plants"),
    ],
)
def test_bad_sets_name_the_parameter(args: tuple, kwargs: dict, message: str) -> None:
    with pytest.raises(rb.InvalidParameterError, match=message):
        rb.PlantSet(*args, **kwargs)


def test_uncertain_draws_uniform_and_normal_parameters_from_its_seed() -> None:
    s = rb.uncertain(
        lambda m, f_res: rb.tf([1.0], [m, 0.0, 0.0]) if f_res > 0 else None,
        n=6,
        seed=7,
        m=(0.9, 1.1),
        f_res=rb.normal(300.0, 30.0),
    )
    rng = np.random.default_rng(7)
    m = rng.uniform(0.9, 1.1, 6)
    f = rng.normal(300.0, 30.0, 6)
    assert s.samples is not None
    np.testing.assert_array_equal(s.samples["m"], m)
    np.testing.assert_array_equal(s.samples["f_res"], f)
    w = np.array([10.0, 100.0])
    np.testing.assert_allclose(s.response(w), [-1 / (mi * w**2) for mi in m], rtol=1e-12)
    assert s.labels == list(range(6))


def test_uncertain_holds_a_number_fixed_and_refuses_bad_ranges() -> None:
    s = rb.uncertain(lambda m, k: rb.tf([k], [m, 0.0, 0.0]), n=3, m=(1.0, 2.0), k=5.0)
    assert s.samples is not None
    np.testing.assert_array_equal(s.samples["k"], [5.0, 5.0, 5.0])
    with pytest.raises(rb.InvalidParameterError, match="lo < hi"):
        rb.uncertain(mass, n=3, m=(2.0, 1.0))
    with pytest.raises(rb.InvalidParameterError, match="n"):
        rb.uncertain(mass, n=0, m=(1.0, 2.0))
    with pytest.raises(rb.InvalidParameterError, match="std"):
        rb.normal(1.0, -1.0)
    with pytest.raises(rb.InvalidParameterError, match="normal"):
        rb.uncertain(mass, n=2, m="heavy")


def _csv(gain: float) -> str:
    f = np.geomspace(1.0, 2000.0, 200)
    g = gain * STAGE.plant.frequency_response(2 * np.pi * f)
    rows = zip(f.tolist(), g.tolist(), strict=True)
    return "freq_hz,re,im\n" + "\n".join(f"{a!r},{b.real!r},{b.imag!r}" for a, b in rows)


def _config(folder: Path, plant: str) -> Path:
    path = folder / "cfg.toml"
    path.write_text(f"[plant]\n{plant}\n\n[controller]{REST}")
    return path


def test_toml_frd_list_is_a_set_of_fits_and_the_loop_simulates_the_median(tmp_path: Path) -> None:
    for name, gain in (("x_hi", 1.1), ("x_mid", 1.0), ("x_lo", 0.9)):
        (tmp_path / f"{name}.csv").write_text(_csv(gain))
    cfg = load_config(_config(tmp_path, 'frd = ["x_hi.csv", "x_mid.csv", "x_lo.csv"]\nfit_order = 2'))
    s = cfg.plant_set
    assert isinstance(s, rb.PlantSet)
    assert s.labels == ["x_hi", "x_mid", "x_lo"]
    assert s.nominal_label == "x_mid"
    assert cfg.fit is not None
    assert cfg.loop.plant is cfg.fit.system
    assert s.nominal.source is cfg.fit
    w = 2 * np.pi * np.array([5.0, 50.0])
    np.testing.assert_allclose(s.response(w)[0], 1.1 * STAGE.plant.frequency_response(w), rtol=1e-6)
    assert cfg.to_dict()["plant"]["frd"] == [str(tmp_path / f"{n}.csv") for n in ("x_hi", "x_mid", "x_lo")]


def test_toml_plant_set_tables_with_labels_and_a_nominal(tmp_path: Path) -> None:
    body = (
        'nominal = "heavy"\n[[plant.set]]\nlabel = "light"\nnum = [1.0]\nden = [0.5, 0.0, 0.0]\n'
        '[[plant.set]]\nlabel = "heavy"\nnum = [1.0]\nden = [2.0, 0.0, 0.0]'
    )
    cfg = load_config(_config(tmp_path, body))
    s = cfg.plant_set
    assert s.labels == ["light", "heavy"]
    assert s.nominal_label == "heavy"
    np.testing.assert_allclose(cfg.loop.plant.frequency_response([10.0]), [-1 / 200.0], rtol=1e-12)


def test_toml_plant_set_errors_name_the_member(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"plant\.set\[1\]"):
        load_config(_config(tmp_path, "[[plant.set]]\nnum = [1.0]\nden = [1.0, 0.0, 0.0]\n[[plant.set]]\nnum = [1.0]"))
    with pytest.raises(ConfigError, match="at least one CSV"):
        load_config(_config(tmp_path, "frd = []\nfit_order = 2"))
