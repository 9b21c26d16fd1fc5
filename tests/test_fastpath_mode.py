"""``fastpath.mode`` reads ``APFCC2D_NUMBA`` from os.environ's own table on every call
(one look-up, no encoding): a change of the variable between calls is seen at once."""

from __future__ import annotations

from apfcc2d import fastpath


def test_mode_follows_the_variable_call_by_call(monkeypatch) -> None:
    monkeypatch.delenv("APFCC2D_NUMBA", raising=False)
    assert fastpath.mode() == "auto"
    for raw, want in (("0", "0"), ("1", "1"), (" 1 ", "1"), ("AUTO", "auto"), ("x", "auto"),
                      ("0", "0")):
        monkeypatch.setenv("APFCC2D_NUMBA", raw)
        assert fastpath.mode() == want, raw
        assert fastpath.numba_allowed() == (want != "0")
    monkeypatch.delenv("APFCC2D_NUMBA")
    assert fastpath.mode() == "auto"
