"""What MAVLink FTP may read: the served roots, and the walk that keeps every path inside them.

Why a virtual namespace: the FTP path space is ``/<root>/<path inside root>``, where each root
is a directory the services chose to publish (the component metadata, the flight logs). No
host path is ever named by a client, so an absolute host path (``/etc/passwd``, the real path
of the state directory) is not a file that happens to be missing: its first component is not a
root, and it is refused. A path is walked one component at a time with ``openat`` and
``O_NOFOLLOW`` from the root's directory, so ``..``, hidden names (``.`` prefix: also the
temporary files of atomic writes) and symbolic links anywhere below a root are refused, and a
link swapped in between a check and the open cannot redirect the walk (docs/mavlink.md#ftp).
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

#: O_NOFOLLOW / O_DIRECTORY exist on Linux and macOS; elsewhere the walk still refuses links
#: by lstat (racy, but the server is read-only).
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_DIRECTORY = getattr(os, "O_DIRECTORY", 0)
#: a FIFO, device or socket swapped in after the lstat must not block the open (a FIFO without
#: a writer blocks an O_RDONLY open for ever: the control thread with it)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)


class PathRefused(Exception):
    """A path outside the served roots (``..``, absolute, hidden, a link): errno says why."""

    def __init__(self, path: str, why: str, code: int = errno.EACCES) -> None:
        super().__init__(f"{path!r}: {why}")
        self.errno = code


@dataclass(frozen=True, slots=True)
class ServedRoot:
    """A directory published read-only as ``/<name>`` over FTP."""

    name: str
    path: Path

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name or self.name.startswith("."):
            raise ValueError(f"FTP root name {self.name!r}: one path component, not hidden")


@dataclass(frozen=True, slots=True)
class Entry:
    """One directory-listing entry: a file with its size, or a directory."""

    name: str
    is_dir: bool
    size: int = 0

    def encode(self) -> bytes:
        """The listing's wire form: ``F<name>\\t<size>`` or ``D<name>`` (NUL added by the caller)."""
        if self.is_dir:
            return b"D" + self.name.encode("utf-8")
        return b"F" + self.name.encode("utf-8") + b"\t" + str(self.size).encode()


def split_path(raw: str) -> list[str]:
    """FTP path text → components below the virtual root; PathRefused for ``..`` and hidden
    names, for backslashes and control characters (no host path syntax gets through)."""
    if any(ord(c) < 32 for c in raw) or "\\" in raw:
        raise PathRefused(raw, "control character or backslash in path", errno.EINVAL)
    parts = [p for p in raw.split("/") if p not in ("", ".")]
    for p in parts:
        if p == "..":
            raise PathRefused(raw, "'..' leaves the served roots")
        if p.startswith("."):
            raise PathRefused(raw, "hidden name")
    return parts


class ServedFiles:
    """Resolve FTP paths inside the served roots; open files and list directories there."""

    def __init__(self, roots: Sequence[ServedRoot]) -> None:
        names = [r.name for r in roots]
        if len(set(names)) != len(names):
            raise ValueError(f"FTP roots with the same name: {names}")
        self.roots = {r.name: r for r in roots}

    def add(self, root: ServedRoot) -> None:
        """Publish one more root (e.g. the flight logs)."""
        if root.name in self.roots:
            raise ValueError(f"FTP root {root.name!r} already served")
        self.roots[root.name] = root

    def _root(self, raw: str, parts: list[str]) -> ServedRoot:
        root = self.roots.get(parts[0])
        if root is None:
            raise PathRefused(raw, "not under a served root (/" + ", /".join(self.roots) + ")")
        return root

    def _walk_dir(self, raw: str, root: ServedRoot, parts: list[str]) -> int:
        """An fd of the directory ``root/parts...``, opened component by component without
        following links; the caller closes it."""
        fd = os.open(root.path, os.O_RDONLY | _DIRECTORY)
        try:
            for p in parts:
                _refuse_link(raw, fd, p)
                nxt = os.open(p, os.O_RDONLY | _DIRECTORY | _NOFOLLOW, dir_fd=fd)
                os.close(fd)
                fd = nxt
        except BaseException:
            os.close(fd)
            raise
        return fd

    def open_file(self, raw: str) -> tuple[int, int]:
        """Open a served regular file read-only: (fd, size). PathRefused, or OSError
        (ENOENT, EISDIR) from the walk."""
        parts = split_path(raw)
        if not parts:
            raise OSError(errno.EISDIR, "the root is a directory")
        root = self._root(raw, parts)
        if len(parts) == 1:
            raise OSError(errno.EISDIR, "a served root is a directory")
        dfd = self._walk_dir(raw, root, parts[1:-1])
        try:
            _refuse_not_regular(_refuse_link(raw, dfd, parts[-1]).st_mode)
            fd = os.open(parts[-1], os.O_RDONLY | _NOFOLLOW | _NONBLOCK, dir_fd=dfd)
        finally:
            os.close(dfd)
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            os.close(fd)
            _refuse_not_regular(st.st_mode)
        return fd, st.st_size

    def list_dir(self, raw: str) -> list[Entry]:
        """The entries of a served directory, sorted by name (a listing is read in pages by
        entry offset, so the order must not change between pages). Links, hidden names and
        anything but regular files and directories are not listed."""
        parts = split_path(raw)
        if not parts:
            return [Entry(n, True) for n in sorted(self.roots) if self.roots[n].path.is_dir()]
        root = self._root(raw, parts)
        fd = self._walk_dir(raw, root, parts[1:])
        try:
            out = []
            for name in sorted(os.listdir(fd)):
                if name.startswith("."):
                    continue
                try:
                    st = os.stat(name, dir_fd=fd, follow_symlinks=False)
                except OSError:
                    continue  # removed meanwhile
                if stat.S_ISDIR(st.st_mode):
                    out.append(Entry(name, True))
                elif stat.S_ISREG(st.st_mode):
                    out.append(Entry(name, False, st.st_size))
            return out
        finally:
            os.close(fd)


def _refuse_link(raw: str, dir_fd: int, name: str) -> os.stat_result:
    """The lstat of ``name`` in ``dir_fd``; PathRefused for a symbolic link."""
    try:
        st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except FileNotFoundError:
        raise OSError(errno.ENOENT, "no such file or directory") from None
    if stat.S_ISLNK(st.st_mode):
        raise PathRefused(raw, "symbolic link")
    return st


def _refuse_not_regular(mode: int) -> None:
    """OSError unless a regular file: EISDIR for a directory, EACCES for a FIFO, device or
    socket (never opened: reading one could block or have side effects)."""
    if stat.S_ISREG(mode):
        return
    if stat.S_ISDIR(mode):
        raise OSError(errno.EISDIR, "a directory")
    raise OSError(errno.EACCES, "not a regular file (FIFO, device or socket)")
