"""What the command-line programs share: a bad input is one line on stderr, not a traceback; a
run directory is locked while train.py uses it, and a start that fails leaves it as it was.

A user error is a ``SystemExit`` with a message, an ``OSError`` or one of the project's input
errors (``ObjectError``, ``DemoFormatError``, ``CheckpointMismatch``, ``CheckpointError``).
``--debug`` (or ``INTERREP_MJX_DEBUG=1``) prints its traceback too.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import os
import shutil
import sys
import traceback
from pathlib import Path
from typing import Callable, Iterator, NoReturn, TypeVar

T = TypeVar("T")
DEBUG_ENV = "INTERREP_MJX_DEBUG"


def user_errors() -> tuple[type[Exception], ...]:
    """The exceptions that mean a bad input (a file, a setting, a run directory), not a bug."""
    from interrep_mjx.assets import ObjectError
    from interrep_mjx.demos.dataset import DemoFormatError
    from interrep_mjx.rl.checkpoint import CheckpointMismatch
    from interrep_mjx.vision.checkpoints import CheckpointError
    return ObjectError, DemoFormatError, CheckpointMismatch, CheckpointError, OSError


def _fail(message: str, code: int, debug: bool) -> NoReturn:
    """Called in an except block: the traceback if debug, then message as one line, exit code."""
    if debug:
        traceback.print_exc()
    print(" ".join(message.split()), file=sys.stderr, flush=True)
    raise SystemExit(code) from None


def run_cli(prog: str, main: Callable[[list[str]], T], argv: list[str] | None = None) -> T:
    """main(argv) where a user error prints ``prog: error: <message>`` (exit code 1) and Ctrl-C
    ``prog: interrupted`` (exit code 130), one line each on stderr."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv or os.environ.get(DEBUG_ENV) == "1"
    try:
        return main(argv)
    except KeyboardInterrupt:
        _fail(f"{prog}: interrupted", 130, debug)
    except SystemExit as e:
        if not isinstance(e.code, str):  # argparse (its message is printed) or a plain exit code
            raise
        _fail(f"{prog}: error: {e.code}", 1, debug)
    except Exception as e:
        if not isinstance(e, user_errors()):
            raise
        _fail(f"{prog}: error: {e}", 1, debug)


def add_debug_flag(parser: argparse.ArgumentParser) -> None:
    """The --debug flag that run_cli reads."""
    parser.add_argument("--debug", action="store_true", help=f"show the traceback of an error (or {DEBUG_ENV}=1)")


def parse_run_ref(parser: argparse.ArgumentParser, flag: str, text: str) -> tuple[Path, int | None]:
    """RUN[:ITER] of a flag: (run directory, checkpoint iteration or None: the latest); parser.error where
    RUN holds no config.json."""
    run, sep, it = text.rpartition(":")
    if not sep or not it.isdigit():
        run, it = text, ""
    if not (Path(run) / "config.json").is_file():
        parser.error(f"--{flag}: {run} is not a run directory (no config.json)")
    return Path(run), int(it) if it else None


def add_object_flags(parser: argparse.ArgumentParser) -> None:
    """--objects / --object-names: a run's rollouts on other objects than its own (``runs.object_overrides``)."""
    parser.add_argument("--objects", default=None,
                        help="folder of meshes, or 'embedded' (default: the run's objects)")
    parser.add_argument("--object-names", default=None, help="comma list: only these objects of --objects")


def check_object_flags(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """parser.error for an --objects folder that does not exist or --object-names without --objects."""
    from interrep_mjx.assets import EMBEDDED
    if args.objects and args.objects != EMBEDDED and not Path(args.objects).is_dir():
        parser.error(f"--objects: no such folder: {args.objects}")
    if args.object_names and not args.objects:
        parser.error("--object-names: needs --objects (for the run's own objects, the folder it was trained on "
                     f"or '{EMBEDDED}')")


def check_ranges(parser: argparse.ArgumentParser, args: argparse.Namespace, at_least: dict[str, int],
                 positive: tuple[str, ...] = (), multiple_of: dict[str, int] | None = None) -> None:
    """parser.error (exit code 2) for a flag below its minimum (at_least), not > 0 (positive; NaN
    included, in both) or not a positive multiple (multiple_of); flags that are None are left alone."""
    given = lambda flags: [(f, getattr(args, f)) for f in flags if getattr(args, f) is not None]
    for flag, value in given(at_least):
        if not value >= at_least[flag]:
            parser.error(f"--{flag} must be >= {at_least[flag]}, got {value}")
    for flag, value in given(positive):
        if not value > 0:
            parser.error(f"--{flag} must be > 0, got {value}")
    for flag, value in given(multiple_of or {}):
        if value < 1 or value % multiple_of[flag]:
            parser.error(f"--{flag} must be a positive multiple of {multiple_of[flag]}, got {value}")


@contextlib.contextmanager
def locked(run_dir: Path) -> Iterator[None]:
    """Holds an exclusive lock on run_dir while the block runs: a second process on it stops at once
    with SystemExit. The folder (and its missing parents) is made, and removed again where the block
    leaves it empty."""
    made = [p for p in (run_dir, *run_dir.parents) if not p.exists()]
    if run_dir.exists() and not run_dir.is_dir():
        raise SystemExit(f"{run_dir}: a file, not a run directory")
    run_dir.mkdir(parents=True, exist_ok=True)
    fd = os.open(run_dir, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SystemExit(f"{run_dir} is in use by another train.py; wait for it to end or pass "
                             "another --out") from None
        try:
            yield
        finally:
            for p in made:  # innermost first; a folder that is not empty stays
                with contextlib.suppress(OSError):
                    p.rmdir()
    finally:
        os.close(fd)


@contextlib.contextmanager
def undo_on_failure(run_dir: Path) -> Iterator[None]:
    """Removes what the block added to run_dir (an existing folder) when it raises, Ctrl-C included."""
    before = set(run_dir.iterdir())
    try:
        yield
    except BaseException:
        for p in set(run_dir.iterdir()) - before:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
        raise
