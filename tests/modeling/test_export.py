"""modeling.export.write_function: the streamed record is exactly ``Function.serialize()``, hashed on the way."""

from __future__ import annotations

import hashlib

import casadi as ca
import pytest

from impulsekit.core.casadi_record import FUNCTION_OPTIONS, read_function
from impulsekit.modeling import export


def _function() -> ca.Function:
    q = ca.SX.sym("q", 3)
    y = ca.vertcat(ca.sin(q[0]) * q[1], ca.cos(q[2]) + q[0] * q[1], q[2] ** 2 - 1.5)
    return ca.Function("f", [q], [y, ca.jacobian(y, q)], ["q"], ["y", "J"], FUNCTION_OPTIONS)


@pytest.mark.parametrize("tag", [export.SAVE_TAG, b"zzzz"], ids=["streamed", "fallback"])
def test_written_bytes_are_serialize_and_hash_is_theirs(tmp_path, monkeypatch, tag):
    monkeypatch.setattr(export, "SAVE_TAG", tag)  # b"zzzz": a casadi whose save() writes something else
    monkeypatch.setattr(export, "_CHUNK", 64)  # many chunks, one of them cut by the tag's position
    f = _function()
    path = tmp_path / "f.casadi"
    digest = export.write_function(f, path)
    text = f.serialize()
    assert path.read_bytes() == text.encode()
    assert digest == hashlib.sha256(text.encode()).hexdigest()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.casadi"]  # the .save file is gone
    g = read_function(path.read_text(), str(path))  # and the loader's whitelist reader accepts it
    assert float(g(q=[0.3, -0.2, 0.7])["y"][1]) == pytest.approx(float(f(q=[0.3, -0.2, 0.7])["y"][1]), rel=1e-15)
