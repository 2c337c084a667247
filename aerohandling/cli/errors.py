"""What a command's failure looks like to a user: one line on stderr and an exit code, never a
traceback.

- bad input or an environment fault (a ValueError such as ConfigError, BundleError or
  PluginError, the store's StoreError, an OSError such as a full disk or a read-only folder,
  SQLite's "database or disk is full"): exit code 2 and ``aerohandling CMD: error: ...``
  naming the file, field or value and what to do;
- Ctrl-C: exit code 130 and one line saying what was kept and how to resume;
- anything else is a bug: exit code 70 (``EX_SOFTWARE``), one line saying where to report it
  and the crash log that holds the full traceback; ``AEROHANDLING_DEBUG=1`` re-raises instead.

Light at import (stdlib only): the parser must stay fast (``tests/test_cli.py``).
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
import time
from pathlib import Path

EXIT_USER = 2
EXIT_INTERNAL = 70  # sysexits.h EX_SOFTWARE
EXIT_INTERRUPTED = 130  # 128 + SIGINT, what a shell reports for Ctrl-C
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE
ISSUES_URL = "https://github.com/aerohandling/aerohandling/issues"  # pyproject [project.urls]
DEBUG_ENV = "AEROHANDLING_DEBUG"


def run_guarded(args: argparse.Namespace) -> int:
    """``args.func(args)`` with the failures mapped as the module docstring says."""
    cmd = args.command
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        _say(cmd, f"interrupted; {interrupted_hint(args)}")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout closed early (`| head`): nobody is left to tell
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except Exception as err:
        message = user_message(err, args)
        if message is not None:
            _say(cmd, f"error: {message}")
            return EXIT_USER
        if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
            raise
        return _internal_error(cmd, err, args)


def _say(cmd: str, text: str) -> None:
    line = " ".join(text.split())  # one line: multi-line messages (field lists) joined
    print(f"aerohandling{' ' + cmd if cmd else ''}: {line}", file=sys.stderr, flush=True)


def startup_failed(err: BaseException, argv: list[str]) -> int:
    """A failure while the parser is built or parses (Ctrl-C, or a bug: there is no
    command yet to blame bad input on)."""
    args = argparse.Namespace(command="", argv=argv)
    if isinstance(err, KeyboardInterrupt):
        _say("", "interrupted; nothing was started")
        return EXIT_INTERRUPTED
    if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
        raise err
    return _internal_error("", err, args)


def _silence_stdout() -> None:
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())  # the interpreter's final flush must not fail again
        os.close(fd)
    except (OSError, ValueError):
        pass


# -- bad input and environment faults -----------------------------------------------------------
def _out(args: argparse.Namespace) -> str:
    """The command's output folder, defaults included (what its messages name)."""
    out = getattr(args, "out", None)
    if out:
        return str(out)
    if args.command == "train":
        return f"runs/lane_keep_{getattr(args, 'algo', 'ppo')}"
    return str(Path("results") / "default")


def _target(args: argparse.Namespace) -> str:
    """What the command writes, as the user named it (an OSError on an open file has no
    file name)."""
    if args.command == "train" and getattr(args, "export_onnx", None):
        return f"--export-onnx {args.export_onnx}"
    return f"--out {_out(args)}"


def _store(args: argparse.Namespace) -> str:
    base = Path(_out(args))
    if args.command == "paper":
        base = base / "track_test"
    return str(base / "results.sqlite")


def _resumable(args: argparse.Namespace) -> bool:
    """Whether rerunning the same command picks up where it stopped (a results store)."""
    if args.command in ("evaluate", "drive"):
        return not getattr(args, "ratings", False) and not getattr(args, "list_joysticks", False)
    return args.command == "paper" and getattr(args, "campaign_results", None) is None


def user_message(err: BaseException, args: argparse.Namespace) -> str | None:
    """The one-line message for bad input or an environment fault; None for a bug."""
    pydantic_core = sys.modules.get("pydantic_core")
    if pydantic_core is not None and isinstance(err, pydantic_core.ValidationError):
        from aerohandling.core.config import format_validation_error

        return format_validation_error(err, err.title)
    if isinstance(err, UnicodeDecodeError):
        return f"a file is not UTF-8 text ({err}); save it as UTF-8"
    if isinstance(err, ValueError):
        return str(err) or type(err).__name__
    if isinstance(err, OSError):
        return os_message(err, args)
    sqlite3 = sys.modules.get("sqlite3")
    if sqlite3 is not None and isinstance(err, sqlite3.Error):
        return sqlite_message(err, args)
    if isinstance(err, MemoryError):
        return "out of memory: make the job smaller (fewer seeds, cars or steps) or free memory"
    return None


def _kept(args: argparse.Namespace) -> str:
    if _resumable(args):
        return "finished runs are kept; rerun the same command to resume"
    return "files already written are left whole"


def os_message(err: OSError, args: argparse.Namespace) -> str:
    """An OSError as what went wrong, where (its file, else the command's output folder) and
    what to do."""
    where = str(err.filename) if err.filename is not None else _target(args)
    if err.filename2 is not None:
        where = f"{err.filename} -> {err.filename2}"
    reason = err.strerror or type(err).__name__
    code = err.errno
    if code in (errno.ENOSPC, getattr(errno, "EDQUOT", -1)):
        return f"{where}: {reason}: free space or choose another --out; {_kept(args)}"
    if code == errno.EROFS:
        return f"{where}: read-only file system; choose a writable folder (--out)"
    if code in (errno.EACCES, errno.EPERM):
        return f"{where}: permission denied; choose a file or folder you can write"
    if code == errno.ENOENT:
        return f"{where}: no such file or folder"
    if code == errno.EISDIR:
        return f"{where}: is a folder where a file is expected"
    if code == errno.ENOTDIR:
        return f"{where}: a part of this path is a file where a folder is expected"
    if code in (errno.EMFILE, errno.ENFILE):
        return f"{where}: too many open files; raise the limit (ulimit -n) or use fewer workers"
    return f"{where}: {reason}"


def sqlite_message(err: Exception, args: argparse.Namespace) -> str | None:
    """SQLite faults of the environment (a full disk, a read-only or locked file); None for
    the rest (a wrong statement is a bug)."""
    text = str(err)
    low = text.lower()
    store = _store(args)
    if "disk is full" in low:
        return f"results store {store}: {text}: free space and rerun; {_kept(args)}"
    if "readonly" in low or "read-only" in low:
        return f"results store {store}: {text}; choose a writable folder (--out)"
    if "locked" in low or "busy" in low:
        return (
            f"results store {store}: {text}: another process is using it; wait for it to "
            "finish or choose another --out"
        )
    if "unable to open" in low:
        return f"results store {store}: {text}; check that --out is a writable folder"
    if "disk i/o" in low:
        return f"results store {store}: {text}; check the disk (space, mount) and rerun"
    if "not a database" in low or "malformed" in low:
        return (
            f"results store {store}: {text}; it was left as it is: move it away or choose "
            "another --out"
        )
    return None


def interrupted_hint(args: argparse.Namespace) -> str:
    """What Ctrl-C left behind and how to go on."""
    if _resumable(args):
        if args.command == "paper":
            return (
                f"the track-test runs finished so far are kept in {Path(_out(args)) / 'track_test'}"
                "; rerun the same command to resume"
            )
        return f"finished work is kept in {_store(args)}; rerun the same command to resume"
    if args.command == "train" and not getattr(args, "export_onnx", None):
        ckpt = latest_checkpoint(Path(_out(args)) / "checkpoints")
        if ckpt is None:
            return "no checkpoint was written yet: rerun the same command to start again"
        return f"checkpoints are kept; continue with --resume {ckpt}"
    return "files already written are left whole (written whole or not at all)"


def latest_checkpoint(folder: Path) -> Path | None:
    """The whole checkpoint with the most steps in ``folder`` (``ckpt_<steps>_steps.zip``).
    Checkpoints are written atomically now, but one cut short in place by an older version
    (or damaged since) is passed over."""
    import zipfile

    found = []
    for p in folder.glob("ckpt_*_steps.zip"):
        steps = p.stem.removeprefix("ckpt_").removesuffix("_steps")
        if steps.isdigit():
            found.append((int(steps), p))
    for _, p in sorted(found, reverse=True):
        try:
            with zipfile.ZipFile(p) as z:
                if "data" in z.namelist() and z.testzip() is None:
                    return p
        except (OSError, zipfile.BadZipFile):
            continue
    return None


# -- bugs ------------------------------------------------------------------------------------------
def issues_url() -> str:
    """The issue tracker: the installed metadata's ``Issues`` URL, else :data:`ISSUES_URL`."""
    try:
        from importlib.metadata import metadata

        for entry in metadata("aerohandling").get_all("Project-URL") or []:
            label, _, url = entry.partition(",")
            if label.strip().lower() in ("issues", "bug tracker") and url.strip():
                return url.strip()
    except Exception:  # no metadata (a bare checkout): the constant
        pass
    return ISSUES_URL


def crash_log_dir() -> Path:
    """``$XDG_CACHE_HOME/aerohandling/logs`` (default ``~/.cache``)."""
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(cache) / "aerohandling" / "logs"


def write_crash_log(cmd: str, text: str) -> Path | None:
    """Write ``text`` to a new crash log (the cache folder, else the temp dir); None when
    neither can be written."""
    import tempfile

    from aerohandling.core.files import atomic_write_text

    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    name = f"crash-{stamp}-{os.getpid()}.log"
    for folder in (crash_log_dir(), Path(tempfile.gettempdir()) / "aerohandling" / "logs"):
        try:
            return atomic_write_text(folder / name, text)
        except OSError:
            continue
    return None


def _internal_error(cmd: str, err: Exception, args: argparse.Namespace) -> int:
    import platform
    import traceback

    from aerohandling import __version__

    argv = getattr(args, "argv", None)
    text = (
        f"aerohandling {__version__}, Python {platform.python_version()} on "
        f"{platform.platform()}\ncommand: aerohandling {' '.join(argv or [cmd])}\n"
        f"time: {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}\n\n"
        + traceback.format_exc()
    )
    log = write_crash_log(cmd, text)
    first = (str(err).splitlines() or [""])[0][:200]
    what = f"{type(err).__name__}: {first}" if first else type(err).__name__
    where = (
        f"the traceback is in {log}"
        if log is not None
        else f"no crash log could be written; rerun with {DEBUG_ENV}=1 for the traceback"
    )
    _say(
        cmd,
        f"internal error ({what}); this is a bug in aerohandling or a plugin it loaded: please "
        f"report it at {issues_url()} with the command and {where}",
    )
    return EXIT_INTERNAL
