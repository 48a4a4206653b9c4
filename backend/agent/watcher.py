"""Polling a folder for finished export files (plain polling: works on every OS and share)."""

from __future__ import annotations

import fnmatch
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

# Names a stand or an editor writes while a file is not complete yet.
_TEMPORARY = ("~*", ".*", "*.tmp", "*.part", "*.partial", "*.crdownload")


@dataclass(frozen=True)
class FinishedRule:
    """When an export counts as finished.

    `stable`: its size and modification time have not changed for `settle_s` seconds;
    `marker`: a file of the same name plus `marker_suffix` (e.g. export.csv.done) exists.
    """

    mode: Literal["stable", "marker"] = "stable"
    settle_s: float = 2.0
    marker_suffix: str = ".done"


@dataclass(frozen=True)
class Seen:
    """A file's size and time when first seen unchanged."""

    size: int
    mtime_ns: int
    since: float


class FolderWatcher:
    """The finished files of one folder (not its subfolders), in the order they finished."""

    def __init__(
        self,
        folder: Path,
        rule: FinishedRule,
        pattern: str = "*",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.folder = folder
        self.rule = rule
        self.pattern = pattern
        self._clock = clock
        self._seen: dict[str, Seen] = {}

    def _candidates(self) -> list[os.DirEntry[str]]:
        with os.scandir(self.folder) as it:
            entries = [e for e in it if e.is_file()]
        return [
            e
            for e in entries
            if fnmatch.fnmatch(e.name.lower(), self.pattern.lower())
            and not any(fnmatch.fnmatch(e.name.lower(), t) for t in _TEMPORARY)
            and not (self.rule.mode == "marker" and e.name.endswith(self.rule.marker_suffix))
        ]

    def finished(self) -> list[Path]:
        """The files that count as finished now, oldest modification first."""
        entries = self._candidates()
        if self.rule.mode == "marker":
            with os.scandir(self.folder) as it:
                names = {e.name for e in it}
            done = [e for e in entries if e.name + self.rule.marker_suffix in names]
        else:
            done = self._settled(entries)
        done.sort(key=lambda e: (e.stat().st_mtime_ns, e.name))
        return [Path(e.path) for e in done]

    def _settled(self, entries: list[os.DirEntry[str]]) -> list[os.DirEntry[str]]:
        now = self._clock()
        present = {}
        done = []
        for e in entries:
            st = e.stat()
            seen = self._seen.get(e.name)
            if seen is None or (seen.size, seen.mtime_ns) != (st.st_size, st.st_mtime_ns):
                seen = Seen(st.st_size, st.st_mtime_ns, now)
            present[e.name] = seen
            if now - seen.since >= self.rule.settle_s:
                done.append(e)
        self._seen = present
        return done

    def marker_of(self, path: Path) -> Path | None:
        """The marker file that finished this export, if the rule uses one."""
        if self.rule.mode != "marker":
            return None
        return path.with_name(path.name + self.rule.marker_suffix)
