"""The entry-point cache (rtctl/plugins/entry_points.py): what it reads equals importlib.metadata, and it is read again
when a distribution is added to the search path."""

from __future__ import annotations

import importlib.metadata
import sys

from rtctl.plugins import entry_points

GROUPS = ("rtctl.plants", "rtctl.programs", "rtctl.transports", "rtctl.machines")


def expected() -> set:
    return {(p.group, p.name, p.value, p.dist.metadata["Name"], p.dist.version)
            for group in GROUPS for p in importlib.metadata.entry_points(group=group)}


def test_the_cache_is_written_then_read_and_equals_importlib_metadata(tmp_path, monkeypatch):
    monkeypatch.setenv("RTCTL_CACHE_DIR", str(tmp_path / "cache"))
    first = entry_points.read(GROUPS)
    assert list((tmp_path / "cache").glob("entry-points-*.json"))
    monkeypatch.setattr(entry_points, "_scan", lambda groups: (_ for _ in ()).throw(AssertionError("rescanned")))
    assert entry_points.read(GROUPS) == first          # from the file, no scan
    assert set(first) == expected()


def test_a_distribution_added_to_the_search_path_is_seen_at_once(tmp_path, monkeypatch):
    monkeypatch.setenv("RTCTL_CACHE_DIR", str(tmp_path / "cache"))
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.setattr(sys, "path", [*sys.path, str(site)])
    before = entry_points.read(GROUPS)
    info = site / "level_plugins-2.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: level-plugins\nVersion: 2.0\n")
    (info / "entry_points.txt").write_text("[rtctl.plants]\nlevel-tank = level_plugins:Tank\n")
    after = entry_points.read(GROUPS)
    assert set(after) - set(before) == {("rtctl.plants", "level-tank", "level_plugins:Tank", "level-plugins", "2.0")}
    (info / "entry_points.txt").write_text("[rtctl.plants]\nlevel-tank = level_plugins:BigTank\n")
    changed = entry_points.read(GROUPS)               # edited in place: its entry_points.txt is watched
    assert ("rtctl.plants", "level-tank", "level_plugins:BigTank", "level-plugins", "2.0") in changed


def test_two_search_paths_keep_a_cache_each(tmp_path, monkeypatch):
    """A command and a campaign worker whose path has the profile's folder (or two commands) read the
    entry points with different paths, alternately: before, each overwrote the other's cache and both read every
    distribution's metadata each time (0.18 s of CPU each)."""
    monkeypatch.setenv("RTCTL_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / "profiles").mkdir()
    command = list(sys.path)
    first = entry_points.read(GROUPS)
    monkeypatch.setattr(sys, "path", [*command, str(tmp_path / "profiles")])
    assert entry_points.read(GROUPS) == first
    monkeypatch.setattr(entry_points, "_scan", lambda groups: (_ for _ in ()).throw(AssertionError("rescanned")))
    monkeypatch.setattr(sys, "path", command)
    assert entry_points.read(GROUPS) == first          # its own file, not overwritten by the other path's
    monkeypatch.setattr(sys, "path", [*command, str(tmp_path / "profiles")])
    assert entry_points.read(GROUPS) == first
