"""Every preset gives the results it gave before the issue-18 refactoring.

tests/data/preset_digests.json holds each preset's output arrays, run for 0.2 s, as
sha256 digests and summary floats (tests/data/make_preset_digests.py wrote it, at
commit f30fcce). On the CPU model and numba version that wrote it, every array must be
bit-identical; elsewhere (another CPU may round differently in the compiled kernels)
the summary floats and metrics must agree to rtol 1e-9.
"""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

import mtbsim

DATA = Path(__file__).with_name("data")
STORED = json.loads((DATA / "preset_digests.json").read_text())


def _maker():
    spec = importlib.util.spec_from_file_location("make_preset_digests",
                                                  DATA / "make_preset_digests.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


MAKER = _maker()
SAME_MACHINE = MAKER.environment() == {"cpu_model": STORED["cpu_model"],
                                       "numba": STORED["numba"]}


def test_every_preset_is_stored():
    assert sorted(STORED["presets"]) == sorted(mtbsim.preset_names())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(STORED["presets"]))
def test_preset_outputs_unchanged(name):
    stored = STORED["presets"][name]
    now = MAKER.preset_outputs(name)
    assert sorted(now["arrays"]) == sorted(stored["arrays"]), "the outputs' names changed"
    if SAME_MACHINE:
        changed = [k for k, e in stored["arrays"].items()
                   if now["arrays"][k]["sha256"] != e["sha256"]]
        assert not changed, f"{name}: arrays not bit-identical: {changed}"
        assert now["metrics"] == stored["metrics"], f"{name}: metrics changed"
        return
    # another CPU or numba: summary values to rtol 1e-9 (digests need the same machine)
    for key, entry in stored["arrays"].items():
        assert now["arrays"][key]["shape"] == entry["shape"], key
        for stat in ("first", "last", "sum"):
            if stat in entry:
                np.testing.assert_allclose(now["arrays"][key][stat], entry[stat],
                                           rtol=1e-9, atol=0, err_msg=f"{name} {key} {stat}"
                                           " (compared as floats: CPU model or numba "
                                           "differs from the stored one)")
    assert sorted(now["metrics"]) == sorted(stored["metrics"])
    np.testing.assert_allclose([now["metrics"][k] for k in sorted(stored["metrics"])],
                               [stored["metrics"][k] for k in sorted(stored["metrics"])],
                               rtol=1e-9, atol=0)
