"""Output folders and files: colony's marker, the checks before a run, and atomic replacement.

Three rules keep a user's data safe (see the README, "colony run"):

- **A marker.** Every folder colony writes holds ``manifest.json``: ``"written_by": "colony"``,
  the command, and each file's size and SHA-256. A folder is colony's, and may be replaced, when
  it is empty, or holds a valid manifest and nothing the manifest does not list, or (an output of
  a colony from before the marker) holds only a run's file names and a ``summary.json`` with
  colony's ``versions``. Anything else is replaced only when the user asks (``--replace``); the
  current folder, a folder that holds it, and a symbolic link never are.
- **Checks first.** `check_out_folder` and `check_out_file` find a bad path (under ``/proc``, a
  file in the way, a folder where a file goes, a place this process cannot write, which they try
  for real, so that they hold for root too) before anything runs.
- **An atomic swap.** `write_folder` writes the new folder beside the old one (a hidden
  ``.NAME.<random>.tmp``, its manifest last), then swaps the two with one ``renameat2(...,
  RENAME_EXCHANGE)`` (Linux 3.15+, through libc): at every instant the path holds the complete
  old or the complete new folder. Where the exchange is missing (another OS, a file system
  without it) it falls back to two renames, old aside to ``.NAME.<random>.old`` then new into
  place; a kill between them leaves no folder at the path for that instant, and `recover`, which
  every later write and check runs first, puts a complete one back. `recover` also removes the
  leftovers of killed writes (a writer locks its temporary folder, so a live one is left alone).

The exchange was chosen over a symbolic link swapped by rename because the output stays a plain
folder: ``rm -r``, ``cp -r``, archives and other tools see what they always saw.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

from colony.output import fault_point, umask

__all__ = [
    "LEGACY_RUN_FILES",
    "MANIFEST",
    "check_can_make",
    "check_out_file",
    "check_out_folder",
    "check_replaceable",
    "exchange",
    "foreign_entries",
    "is_complete",
    "read_manifest",
    "recover",
    "write_file_into",
    "write_files",
    "write_folder",
]

MANIFEST = "manifest.json"
"""The marker colony writes into every output folder (written last, inside the new folder)."""

FORMAT = 1

LEGACY_RUN_FILES = frozenset(
    {
        "terrain.geojson",
        "model.csv",
        "trajectories.csv",
        "trips.csv",
        "summary.json",
        "final.png",
        "run.gif",
        "terrain.png",
        "explore.png",
    }
)
"""The files ``colony run`` (and ``terrain``, ``explore`` by default) wrote into a run's folder
before the marker."""

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


# ---------------------------------------------------------------------- the marker


def manifest_bytes(files: dict[str, bytes], command: str) -> bytes:
    """The manifest of a folder of `files` written by `command` (``run``, ``sweep run``)."""
    record = {
        "written_by": "colony",
        "format": FORMAT,
        "command": command,
        "files": {
            name: {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
            for name, data in sorted(files.items())
        },
    }
    return (json.dumps(record, indent=1, sort_keys=True) + "\n").encode()


def read_manifest(folder: Path) -> dict[str, Any] | None:
    """`folder`'s manifest when it is colony's and well formed, else None."""
    try:
        record = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("written_by") != "colony":
        return None
    files = record.get("files")
    if not isinstance(files, dict):
        return None
    for name, entry in files.items():
        if (
            not isinstance(name, str)
            or "/" in name
            or name in ("", ".", "..", MANIFEST)
            or not isinstance(entry, dict)
            or not isinstance(entry.get("bytes"), int)
        ):
            return None
    added = record.setdefault("added", {})
    if not isinstance(added, dict) or not all(isinstance(k, str) for k in added):
        return None
    return record


def is_complete(folder: Path, names: Collection[str] = ()) -> bool:
    """Whether `folder` holds every file its manifest lists, each of the listed size.

    Args:
        folder: The folder.
        names: Files the folder must hold besides (a sweep's run files).
    """
    folder = Path(folder)
    record = read_manifest(folder)
    if record is None or not set(names) <= set(record["files"]):
        return False
    for name, entry in record["files"].items():
        try:
            st = os.lstat(folder / name)
        except OSError:
            return False
        if not (_is_regular(st.st_mode) and st.st_size == entry["bytes"]):
            return False
    return True


def _is_regular(mode: int) -> bool:
    import stat

    return stat.S_ISREG(mode)


def _colony_summary(path: Path) -> bool:
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    versions = summary.get("versions") if isinstance(summary, dict) else None
    return isinstance(versions, dict) and "colony" in versions


def foreign_entries(
    folder: Path, legacy: Collection[str] = LEGACY_RUN_FILES, *, proof: bool = True
) -> list[str] | None:
    """What in `folder` colony did not write: None when the folder is not colony's at all.

    Args:
        folder: The folder.
        legacy: The names of the files colony wrote into such a folder before the marker.
        proof: Whether such a folder must also hold a ``summary.json`` with colony's
            ``versions`` (a sweep's run folders need not: the sweep's ``sweep.json`` vouches).

    Returns:
        ``[]`` when colony may replace the folder (empty; a valid manifest and nothing it does
        not list; or only `legacy` file names, and the `proof`), the names colony did not write
        when the manifest is valid, else None.
    """
    folder = Path(folder)
    entries = sorted(os.listdir(folder))
    if not entries:
        return []
    record = read_manifest(folder)
    if record is not None:
        mine = {MANIFEST, *record["files"], *record["added"]}
        return [e for e in entries if e not in mine]
    regular = all(_is_regular(os.lstat(folder / e).st_mode) for e in entries)
    if regular and set(entries) <= set(legacy):
        if not proof or _colony_summary(folder / "summary.json"):
            return []
    return None


def check_replaceable(
    folder: Path,
    *,
    option: str,
    legacy: Collection[str] = LEGACY_RUN_FILES,
    proof: bool = True,
    flag: str = "--replace",
) -> list[str]:
    """Problems with replacing the existing folder `folder` (none: colony wrote all of it).

    Args:
        folder: An existing folder.
        option: The option that named it, for the messages.
        legacy: As for `foreign_entries`.
        proof: As for `foreign_entries`.
        flag: The option that replaces it anyway ("" when there is none).
    """
    try:
        foreign = foreign_entries(folder, legacy, proof=proof)
    except OSError as exc:
        return [f"{option}: cannot read {folder}: {exc.strerror}"]
    anyway = f", or add {flag} to replace it and everything in it" if flag else ""
    if foreign is None:
        return [
            f"{option}: {folder} exists and was not written by colony (it holds no {MANIFEST}); "
            f"give a new folder{anyway}"
        ]
    if foreign:
        names = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if foreign[3:] else "")
        return [
            f"{option}: {folder} holds files colony did not write ({names}); move them away{anyway}"
        ]
    return []


# ---------------------------------------------------------------------- checks before a run


def _holds_cwd(path: Path) -> bool:
    here = Path.cwd().resolve()
    try:
        there = path.resolve()
    except (OSError, RuntimeError):
        return False
    return there == here or there in here.parents


def _walk_up(path: Path, option: str) -> tuple[Path | None, list[str]]:
    """The nearest existing folder above `path`, or the problem that no folder can be made."""
    absolute = Path(os.path.abspath(path))
    parts = absolute.parents
    for parent in reversed(parts):  # from the root down
        if parent == absolute:
            break
        try:
            st = os.stat(parent)
        except FileNotFoundError:
            break
        except OSError as exc:
            return None, [f"{option}: cannot reach {parent}: {exc.strerror}"]
        import stat

        if not stat.S_ISDIR(st.st_mode):
            return None, [f"{option}: {parent} is a file, not a folder, so {path} cannot be made"]
    existing = absolute.parent
    while not existing.exists():
        existing = existing.parent
    return existing, []


def _probe(folder: Path, name: str, option: str) -> list[str]:
    """Try for real to make a folder in `folder` (root passes permission bits; /proc does not)."""
    try:
        probe = tempfile.mkdtemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        return [f"{option}: cannot write into {folder}: {exc.strerror}"]
    os.rmdir(probe)
    return []


def check_out_folder(out: Path, *, option: str = "--out", replace: bool = False) -> list[str]:
    """Problems with `out` as a run's output folder, found before the run (none: it can go).

    Recovers what a killed write left beside `out` first (`recover`).

    Args:
        out: The folder.
        option: The option that named it, for the messages.
        replace: Whether the user asked to replace a folder colony did not write.
    """
    out = Path(out)
    shown = str(out)
    if out.name in ("", ".", "..") or _holds_cwd(out):
        return [f"{option}: {shown!r} is the current folder or holds it; give a folder of its own"]
    if out.is_symlink():
        return [f"{option}: {out} is a symbolic link; give the folder itself"]
    problems = check_can_make(out, option=option)
    if problems:
        return problems
    recover(out)
    if not os.path.lexists(out):
        return []
    if not out.is_dir():
        return [f"{option}: {out} exists and is not a folder"]
    return [] if replace else check_replaceable(out, option=option)


def check_can_make(path: Path, *, option: str) -> list[str]:
    """Problems with making `path` (a folder or a file) where it is: a file above it, or a place
    this process cannot write (tried for real). An existing `path` itself is not judged."""
    existing, problems = _walk_up(Path(path), option)
    if problems or existing is None:
        return problems
    return _probe(existing, Path(path).name, option)


def check_out_file(path: Path, *, option: str) -> list[str]:
    """Problems with `path` as a file to write (a drawing, a GeoJSON), found before the work."""
    path = Path(path)
    if path.name in ("", ".", ".."):
        return [f"{option}: {str(path)!r} is a folder, not a file name"]
    if path.is_dir():
        return [f"{option}: {path} is a folder; give a file name (such as {path / 'out.png'})"]
    return check_can_make(path, option=option)


# ---------------------------------------------------------------------- leftovers


def _leftover(out: Path) -> re.Pattern[str]:
    # The names `tempfile.mkdtemp` gives our temporary folders beside `out`.
    return re.compile(rf"^\.{re.escape(out.name)}\.[a-z0-9_]{{8}}\.(tmp|old)$")


def _try_lock(path: Path) -> int | None:
    """A lock on folder `path` (None: a live writer holds it, or it is not a folder)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def recover(out: Path) -> list[str]:
    """Put right what a killed write left beside `out`; returns what was done, in words.

    When `out` is missing (a kill between the fallback's two renames) the complete new folder
    goes into place, or else the old one. Then every other leftover temporary folder of `out`
    that no live writer holds is removed.
    """
    out = Path(out)
    parent = out.parent
    try:
        names = sorted(os.listdir(parent))
    except OSError:
        return []
    pattern = _leftover(out)
    held: list[tuple[Path, int]] = []
    for name in names:
        m = pattern.match(name)
        if m:
            fd = _try_lock(parent / name)
            if fd is not None:
                held.append((parent / name, fd))
    done: list[str] = []
    try:
        if not os.path.lexists(out):
            new = [p for p, _ in held if p.suffix == ".tmp" and is_complete(p)]
            old = [p for p, _ in held if p.suffix == ".old"]
            back = (new or old or [None])[0]
            if back is not None:
                os.rename(back, out)
                done.append(f"restored {out} from {back.name}")
                for path, fd in held:
                    if path == back:
                        os.close(fd)
                held = [(p, fd) for p, fd in held if p != back]
        for path, _ in held:
            shutil.rmtree(path, ignore_errors=True)
            done.append(f"removed {path.name}")
    finally:
        for _, fd in held:
            os.close(fd)
    if done:
        _fsync_dir(parent)
    return done


# ---------------------------------------------------------------------- writing


def exchange(a: Path, b: Path) -> bool:
    """Swap the paths `a` and `b` in one atomic step (Linux ``renameat2`` RENAME_EXCHANGE).

    Returns:
        False when this system or file system has no such call (then nothing changed).

    Raises:
        OSError: the call exists and failed.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        call = libc.renameat2
    except (OSError, AttributeError):
        return False
    call.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    call.restype = ctypes.c_int
    if call(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_file_into(folder: Path, name: str, data: bytes) -> None:
    """Write one new file into a private temporary folder (no temporary name needed there)."""
    fd = os.open(Path(folder) / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    with os.fdopen(fd, "wb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())


def write_folder(out: Path, files: dict[str, bytes], *, command: str = "run") -> Path:
    """Write `files` and their manifest as the folder `out`, replacing an old one atomically.

    The caller has checked `out` (`check_out_folder`, or for a sweep's run folders, its own
    rules). The files go into a hidden folder beside `out`, the manifest last; then the two
    folders are swapped in one step (`exchange`; the fallback is two renames, see the module's
    docstring) and the old one is removed. An exception leaves `out` as it was and no temporary
    folder behind.

    Args:
        out: The folder.
        files: File name -> bytes.
        command: What wrote the folder, for the manifest.

    Returns:
        `out`.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    recover(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    lock = _try_lock(tmp)  # tells `recover` in another process that this one is alive
    swapped = False
    try:
        fault_point(f"{out.name}: temporary folder made")
        for name, data in files.items():
            write_file_into(tmp, name, data)
            fault_point(f"{out.name}: {name} written")
        write_file_into(tmp, MANIFEST, manifest_bytes(files, command))
        os.chmod(tmp, 0o777 & ~umask())
        _fsync_dir(tmp)
        fault_point(f"{out.name}: {MANIFEST} written")
        if os.path.lexists(out):
            if exchange(tmp, out):
                swapped = True
            else:
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
                os.rename(out, old)  # onto the empty folder mkdtemp made
                fault_point(f"{out.name}: old folder moved aside")
                os.rename(tmp, out)
                swapped = True
                tmp = old
        else:
            os.rename(tmp, out)
            swapped = True
        _fsync_dir(out.parent)
        fault_point(f"{out.name}: in place")
        if os.path.lexists(tmp):
            shutil.rmtree(tmp, ignore_errors=True)  # the old folder, now under the temporary name
            fault_point(f"{out.name}: old folder removed")
    except BaseException:
        if not swapped:
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if lock is not None:
            os.close(lock)
    return out


def _register(path: Path, command: str, made: bool) -> None:
    """Note in the manifest of `path`'s folder that colony wrote `path` (`made`: the folder is
    new, so it gets a manifest); a folder without a manifest is the user's and is left alone."""
    folder = path.parent
    record = read_manifest(folder)
    if record is None:
        if not made:
            return
        record = {"written_by": "colony", "format": FORMAT, "command": command, "files": {}}
        record["added"] = {}
    if record["added"].get(path.name) == command or path.name in record["files"]:
        return
    record["added"][path.name] = command
    from colony.output import write_bytes

    write_bytes(folder / MANIFEST, (json.dumps(record, indent=1, sort_keys=True) + "\n").encode())


def write_files(outputs: Sequence[tuple[Path, bytes]], *, command: str) -> None:
    """Write several files all or nothing: each beside its place first, then each into place.

    If putting one into place fails, those already replaced get their old content back (a hard
    link kept it), so every path holds its old file, or none when there was none. A file written
    into a colony output folder is noted in its manifest (so that a later run may replace the
    folder); a folder made for it gets a manifest.

    Args:
        outputs: ``(path, bytes)`` pairs.
        command: What writes them (``terrain``, ``explore``), for the manifest.

    Raises:
        OSError: with ``filename`` the path that failed; every path is as it was.
    """
    temps: list[tuple[Path, Path]] = []
    backups: list[tuple[Path, Path | None]] = []
    try:
        for path, data in outputs:
            path = Path(path)
            made = not path.parent.exists()
            path.parent.mkdir(parents=True, exist_ok=True)
            _register(path, command, made)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            temps.append((path, Path(tmp)))
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            os.chmod(tmp, 0o666 & ~umask())
            fault_point(f"{path.name}: written beside")
        for path, tmp in temps:
            backup: Path | None = None
            if len(temps) > 1 and path.is_file():
                backup = tmp.with_suffix(".old")
                try:
                    os.link(path, backup)
                except OSError:
                    backup = None
            try:
                os.replace(tmp, path)
            except OSError as exc:
                exc.filename = str(path)
                if backup is not None:
                    backup.unlink(missing_ok=True)
                raise
            backups.append((path, backup))
            fault_point(f"{path.name}: replaced")
    except BaseException:
        for path, backup in reversed(backups):
            if backup is not None:
                os.replace(backup, path)
            else:
                path.unlink(missing_ok=True)
        for _, tmp in temps:
            tmp.unlink(missing_ok=True)
        raise
    for _, backup in backups:
        if backup is not None:
            backup.unlink(missing_ok=True)
