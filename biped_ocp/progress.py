"""Progress output for long steps: tqdm on a terminal, plain time-stamped lines otherwise.

The bottom layer (no imports from the package): any module may report what it is doing.

>>> from biped_ocp import progress
>>> with progress.stage("compiling step 3"):       # doctest: +SKIP
...     build()
>>> for item in progress.track(items, "drawing figures"):   # doctest: +SKIP
...     draw(item)

Nothing is printed until a front end calls :func:`enable` (the CLI does, on stderr); library users
stay silent unless they enable it or install their own :func:`set_callback`. Output goes to
stderr so that stdout keeps the command's result.

Modes (:func:`enable` ``mode``): ``"auto"`` picks ``"bar"`` when the stream is a terminal and the
``CI`` environment variable is not set, else ``"plain"``. Both print one time-stamped line when a
stage starts and one with its duration when it ends; :func:`track` shows a tqdm bar in ``"bar"``
mode and a line per tenth of the items in ``"plain"`` mode (no carriage returns, for logs and CI).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import IO, Literal, TypeVar

T = TypeVar("T")
Mode = Literal["auto", "bar", "plain", "off"]
#: ``callback(event, name, elapsed_s)``; event is ``"start"``, ``"end"``, ``"fail"`` or ``"step"``.
Callback = Callable[[str, str, float], None]

_state: dict = {"mode": "off", "stream": None, "t0": time.perf_counter(), "depth": 0, "callback": None}


def enable(mode: Mode = "auto", stream: IO[str] | None = None) -> None:
    """Turn progress output on (or off with ``mode="off"``).

    Parameters
    ----------
    mode : {"auto", "bar", "plain", "off"}
        See the module docstring.
    stream : file, optional
        Default ``sys.stderr``.
    """
    probe = stream or sys.stderr
    if mode == "auto":
        tty = hasattr(probe, "isatty") and probe.isatty()
        mode = "bar" if tty and not os.environ.get("CI") else "plain"
    # None: whatever sys.stderr is when a line is written (it may be replaced, e.g. by a test runner)
    _state.update(mode=mode, stream=stream, t0=time.perf_counter(), depth=0)


def disable() -> None:
    """Turn progress output off."""
    _state["mode"] = "off"


@contextmanager
def tagged(tag: str) -> Iterator[None]:
    """Lines printed in this process while the block runs start with ``tag |`` (a worker's job among
    several printing at once: which start of a multi-start an IPOPT heartbeat belongs to)."""
    before = _state.get("tag")
    _state["tag"] = tag
    try:
        yield
    finally:
        _state["tag"] = before


def lines_only() -> None:
    """Bars become plain lines, other modes stay (forked workers that share the parent's terminal:
    their bars would overwrite each other's)."""
    if _state["mode"] == "bar":
        _state["mode"] = "plain"


def mode() -> str:
    """The current mode (``"off"``, ``"bar"`` or ``"plain"``)."""
    return _state["mode"]


def set_callback(callback: Callback | None) -> None:
    """Also call ``callback(event, name, elapsed_s)`` for every stage (e.g. a GUI or a batch log)."""
    _state["callback"] = callback


def _emit(event: str, name: str, elapsed: float) -> None:
    cb = _state["callback"]
    if cb is not None:
        cb(event, name, elapsed)


def _line(text: str) -> None:
    stream = _state["stream"] or sys.stderr
    stamp = time.perf_counter() - _state["t0"]
    try:
        tag = f"{_state['tag']} | " if _state.get("tag") else ""
        stream.write(f"[{stamp:6.1f} s] {tag}{'  ' * _state['depth']}{text}\n")
    except (ValueError, OSError):  # the stream went away (closed pipe, a test runner's capture): progress
        _state["mode"] = "off"     # output must never break the work it reports on; stop reporting
    stream.flush()


@contextmanager
def stage(name: str) -> Iterator[None]:
    """Report a step: its start, and its end with the elapsed time (or that it was interrupted).

    Parameters
    ----------
    name : str
        What is being done, e.g. ``"compiling step 3"`` or ``"pipeline step 1: stiff robot"``.
    """
    t = time.perf_counter()
    _emit("start", name, 0.0)
    m = _state["mode"]
    if m != "off":
        _line(f"{name} ...")
    _state["depth"] += 1
    try:
        yield
    except BaseException as exc:
        _state["depth"] -= 1
        _emit("fail", name, time.perf_counter() - t)
        if m != "off" and isinstance(exc, Exception):  # an interrupt gets its one line from the front end
            _line(f"{name}: stopped after {time.perf_counter() - t:.1f} s ({type(exc).__name__})")
        raise
    _state["depth"] -= 1
    dt = time.perf_counter() - t
    _emit("end", name, dt)
    if m != "off":
        _line(f"{name}: done in {dt:.2f} s")


def note(text: str) -> None:
    """One time-stamped line about the step just done (a solver's outcome, say), at the current depth;
    nothing when progress output is off."""
    if _state["mode"] != "off":
        _line(text)


def track(items: Iterable[T], name: str, total: int | None = None) -> Iterator[T]:
    """Iterate over ``items`` with a progress bar (terminal) or one line per 10 % (plain).

    Parameters
    ----------
    items : iterable
    name : str
        What each item is, e.g. ``"figures"``.
    total : int, optional
        Number of items (default ``len(items)`` when available).
    """
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]
    m = _state["mode"]
    t = time.perf_counter()
    _emit("start", name, 0.0)
    if m == "bar":
        from tqdm import tqdm  # only on a terminal

        with tqdm(items, desc=("  " * _state["depth"]) + name, total=total, file=_state["stream"] or sys.stderr,
                  leave=False, dynamic_ncols=True) as bar:
            yield from bar
        _line(f"{name}: {total if total is not None else ''} done in {time.perf_counter() - t:.2f} s")
    else:
        step = max(1, (total or 10) // 10)
        k = 0
        for k, item in enumerate(items, 1):
            yield item
            if m == "plain" and total and (k % step == 0 or k == total):
                _line(f"{name}: {k} of {total}")
            _emit("step", name, time.perf_counter() - t)
        if m == "plain" and not total:
            _line(f"{name}: {k} done in {time.perf_counter() - t:.2f} s")
    _emit("end", name, time.perf_counter() - t)


@contextmanager
def heartbeat(name: str, poll: Callable[[], str | None], every_s: float = 10.0) -> Iterator[None]:
    """While the block runs (typically one long call into compiled code), print ``name: poll()``
    every ``every_s`` seconds from a background thread (nothing when ``poll`` returns None or
    progress is off).

    Parameters
    ----------
    name : str
        What is running, e.g. ``"IPOPT"``.
    poll : callable
        Returns the current state in a few words (e.g. ``"iteration 120, objective 12.3"``); it must
        be cheap and must not raise.
    every_s : float
        Seconds between lines.
    """
    if _state["mode"] == "off":
        yield
        return
    stop = threading.Event()
    t = time.perf_counter()

    def run() -> None:
        while not stop.wait(every_s):
            text = poll()
            if text and not stop.is_set():
                _line(f"{name}: {text} ({time.perf_counter() - t:.0f} s)")

    thread = threading.Thread(target=run, name=f"heartbeat: {name}", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=1.0)
