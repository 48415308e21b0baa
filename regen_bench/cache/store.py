"""A content-addressed, multi-process stage cache on a (shared) filesystem.

Layout under ``root``::

    <stage>/<key>/            a published artifact: the stage's files + meta.json
    <stage>/<key>.lock        the key's inter-process lock (kept; tiny)
    <stage>/.tmp-<key>-<pid>-<rand>/   a computation in progress (or a crashed one)
    .scratch/<host>-<pid>-<rand>/      per-instance outputs while caching is off

Protocol of ``get_or_compute`` (enabled):

1. a published ``<stage>/<key>/meta.json`` -> reuse, no lock taken;
2. otherwise take ``filelock.FileLock(<stage>/<key>.lock)``, look again (a
   process we waited for may have published it: reuse, no duplicate work),
   remove the key's orphaned ``.tmp-*`` dirs (nobody else can be computing
   it while we hold the lock), call ``compute(tmp)``, write ``meta.json``
   last and publish with one ``os.rename`` of the directory.

A published directory therefore always holds a complete artifact; a crash
leaves only a ``.tmp-*`` directory, which is never read. The lock is a
``flock``: the kernel releases it when its holder dies, so a stale lock file
never blocks. (flock works on local filesystems and on NFSv4, where Linux
maps it to POSIX locks; the soft-lock fallback of filelock, which would
survive a crash, is turned off.)

With ``enabled=False`` every call computes into a fresh per-call directory
under this instance's ``.scratch`` folder and returns it (``reused=False``);
such directories are never looked up and are removed by ``close()`` (or, if
the process died, by the stale sweep of a later ``StageCache``). Keep the
instance open while you use the paths it returned.
"""

from __future__ import annotations

import logging
import os
import shutil
import socket
import tempfile
import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from filelock import FileLock, Timeout

from .io import load_json, save_json
from .keys import validate_name

__all__ = ["META_FILE", "META_FORMAT", "CacheHit", "StageCache"]

log = logging.getLogger(__name__)

#: File written last into an artifact directory; its presence means complete.
META_FILE = "meta.json"
META_FORMAT = 1

_TMP_PREFIX = ".tmp-"
_SCRATCH_DIR = ".scratch"


@dataclass(frozen=True)
class CacheHit:
    """The outcome of one ``get_or_compute`` call.

    ``seconds`` is the wall time of this call (lookup, lock wait and compute);
    ``meta`` the artifact's ``meta.json`` (``meta["seconds"]`` is the time the
    original computation took, ``meta["result"]`` the dict ``compute``
    returned).
    """

    key: str
    path: Path
    reused: bool
    seconds: float
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def result(self) -> dict[str, Any]:
        """The dict the computation returned (empty if it returned None)."""
        return self.meta.get("result") or {}

    def to_record(self) -> dict[str, Any]:
        """A small JSON-able summary for a cell record's ``stages`` entry."""
        return {"key": self.key, "reused": self.reused,
                "seconds": self.seconds,
                "compute_seconds": float(self.meta.get("seconds", 0.0))}


def _parse_tmp_key(name: str) -> str | None:
    """Key of a ``.tmp-<key>-<pid>-<rand>`` directory name, else None."""
    if not name.startswith(_TMP_PREFIX):
        return None
    parts = name[len(_TMP_PREFIX):].rsplit("-", 2)
    if len(parts) != 3 or not parts[1].isdigit():
        return None
    return parts[0]


def _lock_is_free(lock_path: Path) -> bool:
    """Whether nobody holds ``lock_path`` right now (probe without waiting)."""
    lock = FileLock(lock_path, timeout=0, fallback_to_soft=False)
    try:
        lock.acquire()
    except Timeout:
        return False
    lock.release()
    return True


def _remove_tree(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)


class StageCache:
    """Reuse stage artifacts across cells, processes and machines.

    Parameters
    ----------
    root : Path
        Cache directory (shared by all processes that may reuse artifacts).
    enabled : bool
        ``False`` disables reuse: each call computes into a private scratch
        directory (see the module docstring).
    stale_after_s : float
        At construction, ``.tmp-*``/scratch directories older than this whose
        lock nobody holds are deleted.
    lock_timeout : float or None
        Seconds to wait for another process computing the same key; ``None``
        waits indefinitely (``filelock.Timeout`` is raised on expiry).
    """

    def __init__(self, root: str | os.PathLike, enabled: bool = True, *,
                 stale_after_s: float = 1800.0,
                 lock_timeout: float | None = None):
        self.root = Path(root)
        self.enabled = bool(enabled)
        self.stale_after_s = float(stale_after_s)
        self.lock_timeout = lock_timeout
        self._hits = 0
        self._misses = 0
        self._seconds_saved = 0.0
        self._seconds_computed = 0.0
        self._scratch: Path | None = None
        self._scratch_lock: FileLock | None = None
        self.root.mkdir(parents=True, exist_ok=True)
        self.clean_stale()

    # ------------------------------------------------------------ public

    def lookup(self, stage: str, key: str) -> Path | None:
        """Path of the complete artifact ``stage/key``, or None.

        Always None with caching off (``enabled=False``): nothing published is read then,
        and artifacts computed with caching off are never published.
        """
        final = self._final_dir(stage, key)
        if not self.enabled:
            return None
        return final if (final / META_FILE).is_file() else None

    def get_or_compute(self, stage: str, key: str,
                       compute: Callable[[Path], Mapping[str, Any] | None]
                       ) -> CacheHit:
        """Return the artifact ``stage/key``, computing it at most once.

        ``compute(directory)`` writes the stage's files into ``directory``
        (``meta.json`` is reserved) and may return a small JSON-able dict,
        stored as ``meta["result"]``. If it raises, nothing is published and
        the exception propagates.
        """
        start = time.perf_counter()
        if not self.enabled:
            return self._compute_scratch(stage, key, compute, start)
        final = self.lookup(stage, key)
        if final is not None:
            return self._reuse(key, final, start)
        stage_dir = self._final_dir(stage, key).parent
        stage_dir.mkdir(parents=True, exist_ok=True)
        lock = FileLock(stage_dir / f"{key}.lock",
                        timeout=-1 if self.lock_timeout is None else self.lock_timeout,
                        fallback_to_soft=False)
        with lock:
            final = self.lookup(stage, key)
            if final is not None:
                log.info("cache %s/%s: published by another process while "
                         "waiting", stage, key)
                return self._reuse(key, final, start)
            self._clean_key(stage_dir, key)
            final = stage_dir / key
            if final.exists():  # a directory without meta.json: never trusted
                log.warning("cache %s/%s: removing incomplete artifact", stage, key)
                self._discard(final, key)
            tmp = Path(tempfile.mkdtemp(prefix=f"{_TMP_PREFIX}{key}-{os.getpid()}-",
                                        dir=stage_dir))
            meta = self._run(stage, key, compute, tmp)
            os.rename(tmp, final)
        self._misses += 1
        self._seconds_computed += meta["seconds"]
        log.info("cache %s/%s: computed in %.2f s", stage, key, meta["seconds"])
        return CacheHit(key, final, False, time.perf_counter() - start, meta)

    def stats(self) -> dict[str, float | int]:
        """Counts of this instance: hits, misses, seconds saved (sum of the
        original compute seconds of reused artifacts) and seconds computed."""
        return {"hits": self._hits, "misses": self._misses,
                "seconds_saved": self._seconds_saved,
                "seconds_computed": self._seconds_computed}

    def clean_stale(self, older_than_s: float | None = None) -> int:
        """Delete abandoned ``.tmp-*`` and scratch directories.

        A directory is abandoned when it is older than ``older_than_s``
        (default ``stale_after_s``) and nobody holds its lock. Returns the
        number of directories removed.
        """
        limit = self.stale_after_s if older_than_s is None else older_than_s
        now = time.time()
        removed = 0
        for candidate, lock_path in self._stale_candidates():
            try:
                age = now - candidate.stat().st_mtime
            except FileNotFoundError:
                continue
            if age >= limit and _lock_is_free(lock_path):
                log.info("cache: removing abandoned %s", candidate)
                _remove_tree(candidate)
                if candidate.parent.name == _SCRATCH_DIR:  # per-instance lock name
                    lock_path.unlink(missing_ok=True)
                removed += 1
        return removed

    def close(self) -> None:
        """Remove this instance's scratch directory (caching off) and release
        its lock. Artifacts published in the cache are kept."""
        if self._scratch is not None:
            _remove_tree(self._scratch)
            self._scratch = None
        if self._scratch_lock is not None:
            self._scratch_lock.release()
            Path(self._scratch_lock.lock_file).unlink(missing_ok=True)
            self._scratch_lock = None

    def __enter__(self) -> StageCache:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"StageCache(root={str(self.root)!r}, enabled={self.enabled})"

    # ----------------------------------------------------------- helpers

    def _final_dir(self, stage: str, key: str) -> Path:
        validate_name(stage, "stage")
        validate_name(key, "key")
        return self.root / stage / key

    def _reuse(self, key: str, final: Path, start: float) -> CacheHit:
        meta = load_json(final / META_FILE)
        if not isinstance(meta, dict):
            raise ValueError(f"{final / META_FILE}: expected a JSON object")
        self._hits += 1
        self._seconds_saved += float(meta.get("seconds", 0.0))
        log.info("cache %s/%s: reused (saves %.2f s)", meta.get("stage"), key,
                 float(meta.get("seconds", 0.0)))
        return CacheHit(key, final, True, time.perf_counter() - start, meta)

    def _run(self, stage: str, key: str,
             compute: Callable[[Path], Mapping[str, Any] | None],
             directory: Path) -> dict[str, Any]:
        """Run ``compute`` in ``directory`` and write meta.json; on any error
        remove ``directory`` and re-raise."""
        try:
            t0 = time.perf_counter()
            result = compute(directory)
            seconds = time.perf_counter() - t0
            if result is not None and not isinstance(result, Mapping):
                raise ValueError(f"compute for {stage}/{key} must return a "
                                 f"dict or None, got {type(result).__name__}")
            if (directory / META_FILE).exists():
                raise ValueError(f"compute for {stage}/{key} wrote "
                                 f"{META_FILE}, which is reserved for the cache")
            meta = {"format": META_FORMAT, "stage": stage, "key": key,
                    "created": datetime.now(timezone.utc).isoformat(),
                    "seconds": seconds, "host": socket.gethostname(),
                    "pid": os.getpid(), "result": dict(result or {})}
            save_json(directory / META_FILE, meta)
            os.chmod(directory, 0o755)  # mkdtemp's 0700 would hide it from other accounts
        except BaseException:
            _remove_tree(directory)
            raise
        return load_json(directory / META_FILE)

    def _compute_scratch(self, stage: str, key: str,
                         compute: Callable[[Path], Mapping[str, Any] | None],
                         start: float) -> CacheHit:
        stage_dir = self._scratch_root() / validate_name(stage, "stage")
        stage_dir.mkdir(parents=True, exist_ok=True)
        directory = Path(tempfile.mkdtemp(prefix=f"{validate_name(key, 'key')}-",
                                          dir=stage_dir))
        meta = self._run(stage, key, compute, directory)
        self._misses += 1
        self._seconds_computed += meta["seconds"]
        log.info("cache off %s/%s: computed in %.2f s", stage, key, meta["seconds"])
        return CacheHit(key, directory, False, time.perf_counter() - start, meta)

    def _scratch_root(self) -> Path:
        if self._scratch is None:
            base = self.root / _SCRATCH_DIR
            base.mkdir(parents=True, exist_ok=True)
            name = f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
            lock = FileLock(base / f"{name}.lock", timeout=0, fallback_to_soft=False)
            lock.acquire()
            self._scratch_lock = lock
            self._scratch = base / name
            self._scratch.mkdir()
        return self._scratch

    def _clean_key(self, stage_dir: Path, key: str) -> None:
        """Remove ``key``'s tmp dirs; only call while holding its lock."""
        for entry in stage_dir.iterdir():
            if _parse_tmp_key(entry.name) == key and entry.is_dir():
                log.info("cache: removing orphaned %s", entry)
                _remove_tree(entry)

    def _discard(self, directory: Path, key: str) -> None:
        """Move ``directory`` out of the published namespace, then delete it."""
        aside = directory.parent / f"{_TMP_PREFIX}{key}-{os.getpid()}-x{uuid.uuid4().hex[:8]}"
        os.rename(directory, aside)
        _remove_tree(aside)

    def _stale_candidates(self):
        """(directory, its lock file) for every tmp and scratch directory."""
        for stage_dir in self.root.iterdir():
            if not stage_dir.is_dir():
                continue
            if stage_dir.name == _SCRATCH_DIR:
                for entry in stage_dir.iterdir():
                    if entry.is_dir():
                        yield entry, stage_dir / f"{entry.name}.lock"
                continue
            for entry in stage_dir.iterdir():
                key = _parse_tmp_key(entry.name)
                if key is not None and entry.is_dir():
                    yield entry, stage_dir / f"{key}.lock"
