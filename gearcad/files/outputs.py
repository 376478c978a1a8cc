"""Where outputs go and how they are written.

Every output is written under a temporary name and renamed when complete, so that a failure or
an interrupt never leaves a half-written file or folder behind. A command that writes a design
folder (``gearcad build``, ``check``, ``run``, ``family``) does it inside :func:`design_output`,
the one place that resolves the folder and checks that it lies inside the output root the user
chose (``--out``). It holds a lock so that two runs of one design cannot mix their files, sets
the folder as it was aside and puts it back if the command fails or is interrupted; while it
is active every writer of this module refuses a path outside that root.

Names gearcad gives its temporaries, beside what they belong to:
``.<name>.[<tag>.]gearcad-<pid>-<random>.tmp`` (files, folders, the folder set aside, the run's
journal) and ``.<name>.gearcad.lock``. :func:`recover` removes only names of that form whose
process no longer runs (what a SIGKILL left), after putting back a folder such a run was
writing; nothing else in the output root is touched.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import secrets
import shutil
import signal
from contextlib import contextmanager
from pathlib import Path

from gearcad.core.design import NAME_RULE, check_name
from gearcad.core.errors import DesignError

#: the output roots of the commands running in this process (innermost last)
_ROOTS: list[Path] = []

#: temporaries gearcad writes; group 1 is the writing process
TEMP_NAME = re.compile(r"\..+\.gearcad-(\d+)-[a-z0-9_]+\.tmp")
LOCK_SUFFIX = ".gearcad.lock"


# ---------------------------------------------------------------------------------------------
# the output root and the path check


def resolve_root(out: str | Path) -> Path:
    """The output root ``out``, resolved (symbolic links followed: the root is the user's
    choice); one line if it exists and is not a folder."""
    root = Path(out).expanduser().resolve()
    if root.exists() and not root.is_dir():
        raise DesignError(f"--out {str(out)!r}: exists and is not a folder")
    return root


def inside_root(path: str | Path, root: str | Path | None = None) -> Path:
    """``path`` with its folder resolved; a :class:`DesignError` unless it lies inside ``root``
    (default: the root of the command running, if any). The last component is not followed:
    writers replace it by a rename, which replaces a symbolic link and never writes through it."""
    p = Path(path)
    resolved = p.parent.resolve() / p.name
    base = root if root is not None else (_ROOTS[-1] if _ROOTS else None)
    if base is None:
        return resolved
    base = Path(base).resolve()
    if p.name in ("", ".", "..") or not resolved.is_relative_to(base):
        raise DesignError(f"{str(p)!r}: resolves to {str(resolved)!r}, outside the output root "
                          f"{str(base)!r}; refusing to write there")
    return resolved


def checked_output(path: str | Path) -> Path:
    """The resolved output path (inside the active output root, if any); its folder is
    created."""
    p = inside_root(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


# ---------------------------------------------------------------------------------------------
# temporaries


def temp_name(target: Path, tag: str = "") -> Path:
    """A fresh temporary name beside ``target`` that :func:`remove_stale` recognises."""
    tag = f"{tag}." if tag else ""
    return target.with_name(f".{target.name}.{tag}gearcad-{os.getpid()}-"
                            f"{secrets.token_hex(4)}.tmp")


def temp_dir(target: str | Path, tag: str = "") -> Path:
    """Create and return an empty temporary folder beside ``target``."""
    target = checked_output(target)
    while True:
        tmp = temp_name(target, tag)
        try:
            tmp.mkdir()
            return tmp
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_stale(folder: str | Path, keep=()) -> list[Path]:
    """Remove, in ``folder`` only, the temporaries gearcad wrote whose process has ended (a
    SIGKILL leaves them), except the names in ``keep``; anything else is left alone. Returns
    what was removed."""
    folder = Path(folder)
    removed = []
    try:
        entries = list(os.scandir(folder))
    except (FileNotFoundError, NotADirectoryError):
        return removed
    for e in entries:
        m = TEMP_NAME.fullmatch(e.name)
        if m is None or e.name in keep or _alive(int(m.group(1))):
            continue
        path = Path(e.path)
        if e.is_dir(follow_symlinks=False):
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        removed.append(path)
    return removed


def new_file_mode() -> int:
    """The permissions an ordinary new file gets under the current umask."""
    return 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# ---------------------------------------------------------------------------------------------
# atomic files and folders


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; on success rename it onto ``path`` (with the
    permissions an ordinary new file gets)."""
    target = checked_output(path)
    tmp = temp_name(target)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(errno.ENOENT, "the writer wrote nothing", str(target))
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        if tmp.is_dir() and not tmp.is_symlink():
            shutil.rmtree(tmp, ignore_errors=True)
        elif os.path.lexists(tmp):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(path: str | Path, data) -> Path:
    """``data`` as strict JSON (RFC 8259), written atomically. JSON has no NaN or Infinity: a
    number that is not finite (a backlash where no CS flank faces the tooth, an infinite
    radius of a flat contact) is written as ``null``; numpy arrays and scalars and paths as
    their plain values."""
    return write_text(path, json_text(data) + "\n")


def json_text(data) -> str:
    """``data`` as strict JSON text, indented (:func:`write_json`). Most records have no
    number that is not finite: they are encoded as they are, and only one that has is first
    rewritten by :func:`finite_json` (the same text either way)."""
    try:
        return json.dumps(data, indent=2, allow_nan=False, default=json_default)
    except ValueError:
        return json.dumps(finite_json(data), indent=2, allow_nan=False, default=json_default)


def finite_json(o):
    """``o`` with every non-finite float (Python or numpy, in dicts, lists, tuples and arrays)
    replaced by None; everything else as it is."""
    import numpy as np

    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: finite_json(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [finite_json(v) for v in o]
    if isinstance(o, np.ndarray):
        return finite_json(o.tolist())
    if isinstance(o, np.floating):
        return finite_json(float(o))
    return o


def json_default(o):
    """JSON for numpy arrays and scalars and paths."""
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


@contextmanager
def signals_held():
    """SIGINT and SIGTERM wait until the block is done (a rename pair is not cut in half)."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not POSIX
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _swap_in(tmp: Path, target: Path) -> None:
    """Put the complete folder ``tmp`` at ``target``, replacing what was there whole."""
    os.chmod(tmp, 0o777 & ~_umask())
    with signals_held():
        if os.path.lexists(target):
            old = temp_name(target, "old")
            os.replace(target, old)
            os.replace(tmp, target)
        else:
            os.replace(tmp, target)
            old = None
    if old is not None:
        if old.is_dir() and not old.is_symlink():
            shutil.rmtree(old, ignore_errors=True)
        else:
            old.unlink(missing_ok=True)


@contextmanager
def atomic_dir(path: str | Path):
    """Yield a temporary folder beside ``path``; on success it replaces ``path`` whole."""
    target = checked_output(path)
    tmp = temp_dir(target)
    try:
        yield tmp
        _swap_in(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


# ---------------------------------------------------------------------------------------------
# one design folder under the output root


@contextmanager
def output_root(out: str | Path):
    """Make ``out`` the output root of the writers for the duration of the block; the folder
    is created if needed (and removed again if the block fails and left it empty)."""
    root = resolve_root(out)
    created = not root.exists()
    root.mkdir(parents=True, exist_ok=True)
    _ROOTS.append(root)
    try:
        yield root
    except BaseException:
        if created:
            try:
                root.rmdir()
            except OSError:
                pass
        raise
    finally:
        _ROOTS.remove(root)


def design_path(root: str | Path, name: str) -> Path:
    """``root/name`` after the name rule and the path check; a symbolic link there that leads
    outside the root is refused."""
    check_name(name)
    root = Path(root).resolve()
    path = root / name
    if path.is_symlink():
        real = path.resolve()
        if not real.is_relative_to(root) or real == root:
            raise DesignError(f"{str(path)!r}: a symbolic link to {str(real)!r}, outside the "
                              f"output root; remove it or choose another --out")
    elif path.exists() and not path.is_dir():
        raise DesignError(f"{str(path)!r}: exists and is not a folder")
    return inside_root(path, root)


@contextmanager
def design_lock(path: Path):
    """An exclusive lock for writing the design folder ``path``; a second run of the same
    design is refused with one line while the first runs. The lock dies with its process."""
    import fcntl

    lock = path.with_name(f".{path.name}{LOCK_SUFFIX}")
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o666)
        except OSError as exc:
            raise DesignError(f"{str(lock)!r}: cannot open the lock ({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise DesignError(f"{str(path)!r}: another gearcad run is writing this design "
                              f"now (lock {lock.name}); wait for it or use another --out"
                              ) from None
        try:   # the file may have been unlinked by its last holder before we locked it
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        yield lock
    finally:
        try:
            os.unlink(lock)
        finally:
            os.close(fd)


def _link_or_copy(src, dst):
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)


def _ignore_temporaries(folder, names):
    return [n for n in names if TEMP_NAME.fullmatch(n) or n.endswith(LOCK_SUFFIX)]


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif os.path.lexists(path):
        path.unlink(missing_ok=True)


def _journal_name(path: Path) -> Path:
    return temp_name(path, "running")


def _journals(root: Path) -> list[tuple[Path, dict, bool]]:
    """(journal, entry, writer alive) of every readable run journal in ``root``."""
    out = []
    for n in os.listdir(root):
        m = TEMP_NAME.fullmatch(n)
        if m is None or n.startswith("..") or ".running.gearcad-" not in n:
            continue
        try:
            entry = json.loads((root / n).read_text(encoding="utf-8"))
            str(entry["folder"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        out.append((root / n, entry, _alive(int(m.group(1)))))
    return out


def _undo(root: Path, journal: Path, entry: dict) -> str | None:
    folder = root / str(entry["folder"])
    backup = root / str(entry["backup"]) if entry.get("backup") else None
    if folder.parent != root or (backup is not None and backup.parent != root):
        return None                      # not a journal gearcad wrote: leave it alone
    what = None
    if backup is None:                   # the folder did not exist before that run
        if entry.get("started") and os.path.lexists(folder):
            _remove(folder)
            what = f"removed {folder.name}/, left incomplete by a killed run"
    elif backup.is_dir():                # put the folder back as it was
        if os.path.lexists(folder):
            trash = temp_name(folder, "trash")
            os.replace(folder, trash)
            _remove(trash)
        os.replace(backup, folder)
        what = f"restored {folder.name}/ as it was before a killed run"
    journal.unlink(missing_ok=True)
    return what


def recover(root: str | Path, holding: str | None = None) -> list[str]:
    """Undo what runs killed in the middle (SIGKILL, power loss) left in ``root``: a design
    folder such a run was writing is put back as it was before, and the run's temporaries are
    removed. Only names gearcad wrote are touched. ``holding``: the design whose lock the
    caller holds; any other design is recovered only under its own lock (skipped while a run
    of it is going). Returns what was done, one line each."""
    root = Path(root)
    done = []
    if not root.is_dir():
        return done
    for journal, entry, alive in _journals(root):
        if alive:
            continue
        folder = str(entry["folder"])
        try:
            if folder == holding:
                what = _undo(root, journal, entry)
            else:
                if not NAME_RULE.fullmatch(folder):
                    continue
                with design_lock(root / folder):
                    what = _undo(root, journal, entry)
        except DesignError:             # that design is being written now
            continue
        if what:
            done.append(what)
    # backups that a journal still names wait for that journal's design
    keep = set()
    for journal, e, _ in _journals(root):
        if NAME_RULE.fullmatch(str(e["folder"])):
            keep |= {journal.name, str(e.get("backup") or "")}
    done += [f"removed {p.name}" for p in remove_stale(root, keep)]
    done += [f"removed {p.name}" for p in _remove_free_locks(root)]
    return done


def _remove_free_locks(root: Path) -> list[Path]:
    """Lock files nobody holds (their holder was killed before it could remove them)."""
    import fcntl

    removed = []
    for n in os.listdir(root):
        if not (n.startswith(".") and n.endswith(LOCK_SUFFIX)):
            continue
        lock = root / n
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CLOEXEC | os.O_NOFOLLOW)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if os.fstat(fd).st_ino == os.stat(lock).st_ino:
                os.unlink(lock)
                removed.append(lock)
        except OSError:   # held by a live run, or gone already
            pass
        finally:
            os.close(fd)
    return removed


@contextmanager
def design_output(out: str | Path, name: str, keep_existing: bool = True):
    """The folder ``<out>/<name>/`` of one design, written whole or not at all.

    The name is checked and the folder resolved inside the output root; a lock keeps a second
    run of the same design out. The folder as it was is set aside (the files already there
    stay, as links, when ``keep_existing``); when the block ends without error the copy set
    aside is dropped, on an error or an interrupt the folder is put back as it was, so the
    output root is left as it was. What killed runs left is undone first (:func:`recover`).
    Yields the design folder (under ``out`` as given). Files kept from before are links to the files set aside:
    writers replace files (as every writer here does), they never write into one.
    """
    with output_root(out) as root:
        path = design_path(root, name)
        with design_lock(path):
            recover(root, holding=path.name)
            remove_stale(path)
            journal = _journal_name(path)
            backup = temp_name(path, "old") if os.path.lexists(path) else None
            entry = {"folder": path.name, "backup": backup.name if backup else None,
                     "started": False}
            write_text(journal, json.dumps(entry))
            stage = None
            try:
                if backup is not None:
                    stage = temp_name(path)
                    if keep_existing and path.is_dir():
                        shutil.copytree(path, stage, symlinks=True, ignore=_ignore_temporaries,
                                        copy_function=_link_or_copy)
                    else:
                        stage.mkdir()
                    with signals_held():
                        os.replace(path, backup)
                        os.replace(stage, path)
                    stage = None
                else:
                    write_text(journal, json.dumps(dict(entry, started=True)))
                    path.mkdir()
                # relative if the user gave a relative root, '..' and links resolved
                yield path if Path(out).is_absolute() else Path(os.path.relpath(path))
            except BaseException:
                with signals_held():
                    trash = None
                    if stage is not None:
                        _remove(stage)
                    if backup is None:
                        trash = path
                    elif backup.is_dir():
                        if os.path.lexists(path):
                            trash = temp_name(path, "trash")
                            os.replace(path, trash)
                        os.replace(backup, path)
                    if trash is not None:
                        _remove(trash)
                    journal.unlink(missing_ok=True)
                raise
            else:
                # the new folder is in place: an interrupt now must not leave the old one
                # half removed
                with signals_held():
                    journal.unlink(missing_ok=True)
                    if backup is not None:
                        _remove(backup)
