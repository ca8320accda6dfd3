"""The command line keeps freed memory for reuse; the user's MALLOC_* settings win."""

import sys

import pytest

from aclight import allocator, cli


def test_a_users_malloc_setting_wins(monkeypatch):
    monkeypatch.setenv("MALLOC_ARENA_MAX", "2")
    assert allocator.keep_freed_memory() is False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt is Linux's")
def test_glibc_takes_the_settings(monkeypatch):
    for key in [k for k in __import__("os").environ if k.startswith("MALLOC_")]:
        monkeypatch.delenv(key)
    import ctypes

    try:
        ctypes.CDLL(None).mallopt
    except AttributeError:
        pytest.skip("no mallopt here (not glibc)")
    assert allocator.keep_freed_memory() is True


def test_the_command_line_asks_for_it(monkeypatch):
    called = []
    monkeypatch.setattr(cli, "keep_freed_memory", lambda: called.append(True) or True)
    monkeypatch.setattr(sys, "argv", ["aclight", "--version"])
    with pytest.raises(SystemExit):
        cli.main()
    assert called == [True]
