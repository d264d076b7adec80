"""Stored fits: a hit is the float a fresh computation gives, a new code or argument computes."""

import math

import pytest

from hopper_sim import materials as mat
from hopper_sim import memo
from hopper_sim.contact.units import ContactModel, damping_for_restitution


@pytest.fixture
def counted(tmp_path, monkeypatch):
    monkeypatch.setattr(memo, "_directory", tmp_path)
    calls = []

    @memo.stored
    def square(x, scale=1.0):
        calls.append(x)
        return scale * x * x

    return square, calls, tmp_path


def test_second_call_reads_the_stored_value(counted):
    square, calls, where = counted
    assert square(0.1) == 0.1 * 0.1
    assert square(0.1) == 0.1 * 0.1
    assert calls == [0.1]
    assert len(list(where.glob("square-*.json"))) == 1


def test_other_arguments_compute_afresh(counted):
    square, calls, _ = counted
    square(0.1)
    square(0.1, scale=2.0)
    assert square(1 / 10) == 0.1 * 0.1  # the same float: a hit
    assert square(0.1 + 2**-56) == (0.1 + 2**-56) ** 2  # the next float up: computed
    assert calls == [0.1, 0.1, 0.1 + 2**-56]


def test_a_file_for_another_call_or_a_broken_file_is_not_used(counted):
    square, calls, where = counted
    square(0.3)
    (stored_file,) = where.glob("square-*.json")
    stored_file.write_text('{"call": "something else", "value": 1.0}')
    assert square(0.3) == 0.3 * 0.3
    stored_file.write_text('{"call": ')
    assert square(0.3) == 0.3 * 0.3
    assert calls == [0.3, 0.3, 0.3]


def test_nowhere_to_write_still_computes(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setattr(memo, "_directory", blocked / "memo")  # under a file: mkdir fails
    calls = []

    @memo.stored
    def half(x):
        calls.append(x)
        return x / 2

    assert half(3.0) == 1.5 and half(3.0) == 1.5
    assert calls == [3.0, 3.0]


def test_non_finite_results_are_not_stored(counted):
    square, calls, where = counted
    assert math.isinf(square(1e200))
    assert math.isinf(square(1e200))
    assert calls == [1e200, 1e200] and not list(where.glob("*.json"))


def test_edited_code_gets_another_directory(monkeypatch):
    monkeypatch.setattr(memo, "_directory", None)
    here = memo.memo_dir()
    monkeypatch.setattr(memo, "_directory", None)
    monkeypatch.setattr(memo, "code_fingerprint", lambda *parts: "edited")
    assert memo.memo_dir() != here
    assert memo.memo_dir().parent == here.parent  # beside the compiled kernels


def test_stored_fits_are_the_computed_ones_to_the_bit(tmp_path, monkeypatch):
    monkeypatch.setattr(memo, "_directory", tmp_path)
    contact = ContactModel(model="elastic")
    fresh = damping_for_restitution.uncached(contact, 0.7, 0.5, shape="disk", thickness=0.003,
                                             diameter=0.006)
    first = damping_for_restitution(contact, 0.7, 0.5, shape="disk", thickness=0.003, diameter=0.006)
    again = damping_for_restitution(contact, 0.7, 0.5, shape="disk", thickness=0.003, diameter=0.006)
    assert first == fresh and again == fresh
    t = mat.line_contact_time.uncached(1e-4, 0.006, 1e6, 0.003, 1.0)
    assert mat.line_contact_time(1e-4, 0.006, 1e6, 0.003, 1.0) == t
    assert mat.line_contact_time(1e-4, 0.006, 1e6, 0.003, 1.0) == t
    assert len(list(tmp_path.glob("damping_for_restitution-*.json"))) == 1
