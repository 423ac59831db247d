"""The table cache: a table is read back exactly as computed, only for the inputs and code that
wrote it, and a missing, broken or unwritable cache costs time, never a wrong value."""

from __future__ import annotations

import numpy as np
import pytest

from osor_actuator import load_fast_path_settings, load_hand_model
from osor_actuator.fast import FastHand
from osor_actuator.slopes import TabulatedInverse
from osor_config import table_cache
from osor_config.table_cache import CACHE_DIR_ENV, cached_arrays, table_key
from osor_gestures.library import load_gesture_library


class Counted:
    """A table's computation that counts its calls."""

    def __init__(self, scale: float) -> None:
        self.scale, self.calls = scale, 0

    def __call__(self) -> dict[str, np.ndarray]:
        self.calls += 1
        return {"values": self.scale * np.arange(5.0), "count": np.array(3)}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv(CACHE_DIR_ENV, str(folder))
    return folder


def test_a_table_is_computed_once_and_read_back_exactly_for_the_same_inputs_only(cache):
    compute = Counted(2.0)
    first = cached_arrays("demo", (2.0, np.ones(3)), compute)
    again = cached_arrays("demo", (2.0, np.ones(3)), compute)
    assert compute.calls == 1
    assert first.keys() == again.keys() and all(np.array_equal(first[k], again[k]) for k in first)
    cached_arrays("demo", (2.0, np.full(3, 1.0 + 1e-12)), compute)  # inputs that differ in the last bit
    assert compute.calls == 2
    assert len(list(cache.glob("demo-*.npz"))) == 2


def test_a_change_of_code_names_another_table(cache, monkeypatch):
    key = table_key("demo", 1.0)
    monkeypatch.setattr(table_cache, "source_digest", lambda: "another version of the code")
    assert table_key("demo", 1.0) != key


@pytest.mark.parametrize("content", [b"", b"not a table at all", b"PK\x03\x04 cut short"])
def test_a_broken_file_is_computed_again_and_replaced(cache, content):
    compute = Counted(1.0)
    cached_arrays("demo", (1,), compute)
    (path,) = cache.glob("demo-*.npz")
    path.write_bytes(content)
    table = cached_arrays("demo", (1,), compute)
    assert compute.calls == 2 and np.array_equal(table["values"], np.arange(5.0))
    assert np.array_equal(cached_arrays("demo", (1,), compute)["values"], np.arange(5.0))
    assert compute.calls == 2  # the replaced file is whole again


def test_no_cache_or_one_that_cannot_be_written_still_gives_every_table(tmp_path, monkeypatch):
    compute = Counted(1.0)
    monkeypatch.setenv(CACHE_DIR_ENV, "")
    cached_arrays("demo", (1,), compute)
    cached_arrays("demo", (1,), compute)
    assert compute.calls == 2
    blocked = tmp_path / "a file, not a folder"
    blocked.write_text("")
    monkeypatch.setenv(CACHE_DIR_ENV, str(blocked / "cache"))
    assert np.array_equal(cached_arrays("demo", (1,), compute)["values"], np.arange(5.0))
    assert compute.calls == 3


def test_the_model_s_tables_and_the_library_from_the_cache_equal_those_computed(cache, monkeypatch):
    model, fast = load_hand_model(), load_fast_path_settings()
    pressure = np.random.default_rng(3).uniform(-50e3, 140e3, (50, 12))
    angle = np.random.default_rng(4).uniform(-0.2, 1.4, (50, 12))

    def build():
        hand = FastHand(model, fast.low_pa, fast.high_pa, fast.points, fast.interpolation)
        loaded = load_hand_model()
        brackets = [np.concatenate(bank.bracket) for bank in (loaded.proximal, loaded.distal, loaded.palm)]
        tables = [hand.angles(p) for p in pressure], TabulatedInverse(model).pressures_for(angle)
        return *tables, load_gesture_library(), brackets

    monkeypatch.setenv(CACHE_DIR_ENV, "")
    computed = build()  # no cache: every table computed
    monkeypatch.setenv(CACHE_DIR_ENV, str(cache))
    build()
    stored = sorted(p.name.split("-")[0] for p in cache.glob("*.npz"))
    assert stored.count("fast_hand") == 1 and stored.count("slope_table") == 2 and stored.count("opposition") >= 4
    assert stored.count("chamber_bracket") >= 3
    read = build()  # every table read from the cache
    for mine, theirs in zip(computed[0], read[0], strict=True):
        assert all(np.array_equal(a, b) for a, b in zip(mine, theirs, strict=True))
    assert np.array_equal(computed[1], read[1], equal_nan=True)
    assert computed[2].names == read[2].names
    for name in computed[2].names:
        assert np.array_equal(computed[2][name].target_rad, read[2][name].target_rad, equal_nan=True), name
    for mine, theirs in zip(computed[3], read[3], strict=True):
        assert np.array_equal(mine, theirs)
