"""Factory fixtures that clean up: what a test makes through one is closed (or stopped) when the test ends."""

from __future__ import annotations

from collections.abc import Callable, Iterator


def closing(make: Callable, close: Callable = lambda thing: thing.close()) -> Iterator[Callable]:
    """The body of a factory fixture (``yield from closing(...)``): yields a factory that calls ``make``; at
    the end of the test ``close`` is called on everything it made, in order."""
    made = []

    def factory(*args, **kwargs):
        thing = make(*args, **kwargs)
        made.append(thing)
        return thing

    yield factory
    for thing in made:
        close(thing)
