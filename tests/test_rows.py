"""The two implementations of the rows' protocol (mpsph.decomposition.rows.Rows), on the host and
on a GPU, define every method it declares with its parameters, and nothing else public: the halo
and the solver can take either.  A class that leaves one out, or names a parameter otherwise,
fails the check (the planted classes)."""
import inspect
import re
from pathlib import Path

import pytest

from mpsph.decomposition.rows import HostRows, Rows
from mpsph.gpu.backend import DeviceRows

ROOT = Path(__file__).resolve().parents[1]


def _methods(cls):
    return {n: f for n, f in vars(cls).items() if callable(f) and not n.startswith("_")}


def mismatches(cls):
    """How `cls` departs from Rows: methods missing or extra, and parameters that differ."""
    want, have = _methods(Rows), _methods(cls)
    out = [f"missing {n}" for n in sorted(set(want) - set(have))]
    out += [f"extra {n}" for n in sorted(set(have) - set(want))]
    for n in sorted(set(want) & set(have)):
        a, b = (list(inspect.signature(f).parameters) for f in (want[n], have[n]))
        if a != b:
            out.append(f"{n}{tuple(b)} is not {n}{tuple(a)}")
    return out


@pytest.mark.parametrize("cls", [HostRows, DeviceRows])
def test_each_implements_the_protocol(cls):
    assert mismatches(cls) == []


def test_the_halo_and_the_solver_take_the_protocol_alone():
    """What decomposition/halo.py and the solver take of a `rows` is what Rows declares, all of it."""
    used = set()
    for f in (ROOT / "decomposition" / "halo.py", ROOT / "mpsph" / "solver" / "simulation.py"):
        used |= set(re.findall(r"\brows\.(\w+)\b", f.read_text()))
    assert used - {"Rows"} == set(_methods(Rows))


def test_a_missing_method_or_a_renamed_parameter_fails():
    missing = type("Missing", (), {n: f for n, f in vars(HostRows).items() if n != "place"})
    assert mismatches(missing) == ["missing place"]
    renamed = type("Renamed", (), dict(vars(HostRows), send=lambda self, rows, names, shift, sign: None))
    assert mismatches(renamed) == [
        "send('self', 'rows', 'names', 'shift', 'sign') is not send('self', 'idx', 'names', 'shift', 'sign')"]
