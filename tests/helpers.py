"""Assertion helpers shared by the tests.

Messages of rrm_fast are wrapped to a terminal width (the command line prints one
paragraph of 88 columns, argparse wraps its help to $COLUMNS), so where a line breaks
depends on what the message holds, e.g. the length of a temporary path. Every assertion
about message text compares the text with its whitespace normalised: :func:`squash` it,
or use :func:`raises` / :func:`warns` instead of ``pytest.raises(match=...)`` /
``pytest.warns(match=...)``.
"""

import contextlib
import re

import pytest

__all__ = ["squash", "assert_in", "assert_search", "search", "raises", "warns"]


def squash(text) -> str:
    """``text`` with every run of whitespace (newlines too) replaced by one space."""
    return " ".join(str(text).split())


def search(pattern, text):
    """``re.search`` of ``pattern`` in the squashed ``text`` (spaces in ``pattern`` too)."""
    return re.search(squash_pattern(pattern), squash(text))


def squash_pattern(pattern: str) -> str:
    """A regex whose literal runs of blanks match one space of squashed text."""
    return re.sub(r"(?<!\\) +", " ", pattern)


def assert_in(text, *parts):
    """Every one of ``parts`` occurs in ``text``, whitespace normalised on both sides."""
    flat = squash(text)
    for part in parts:
        assert squash(part) in flat, f"{part!r} not in {text!r}"


def assert_search(pattern, text):
    """``pattern`` (a regex) matches somewhere in the squashed ``text``; returns the match."""
    m = search(pattern, text)
    assert m, f"{pattern!r} does not match {text!r}"
    return m


@contextlib.contextmanager
def raises(expected, match):
    """``pytest.raises(expected, match=match)``, matched against the squashed message."""
    with pytest.raises(expected) as info:
        yield info
    assert_search(match, str(info.value))


@contextlib.contextmanager
def warns(expected, match):
    """``pytest.warns(expected, match=match)``, matched against squashed messages."""
    with pytest.warns(expected) as record:
        yield record
    messages = [str(w.message) for w in record if issubclass(w.category, expected)]
    assert any(search(match, m) for m in messages), f"{match!r} matches none of {messages!r}"


def sigint_as_from_a_terminal():
    """``preexec_fn`` for a child that a test interrupts: SIGINT at its default, unblocked.

    A child inherits an ignored or blocked SIGINT from its parent (Python keeps SIG_IGN at
    start-up), and a Ctrl-C test would then see a run that never stops. In one CI run the
    test process had passed such a SIGINT on (cause not found; NOTES.md): a shell starts
    an interactive command with the default, so the child gets that here too.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
