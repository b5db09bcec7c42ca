"""Stale Fast DDS shared-memory files: removed only when no live process holds them."""

import fcntl

from vs_bringup.shm import remove_stale


def test_only_unlocked_fastdds_files_are_removed(tmp_path):
    stale = ["fastrtps_port7411", "fastrtps_port7411_el", "sem.fastrtps_port7411_mutex"]
    live = ["fastrtps_0123456789abcdef", "fastrtps_0123456789abcdef_el"]
    # not Fast DDS's, or a port without a lock file (Fast DDS's own cleaner leaves those too)
    other = ["fastrtps_port7411.txt", "lttng-ust-wait-6", "sem.other_mutex", "fastrtps_port7413"]
    for name in stale + live + other:
        (tmp_path / name).write_bytes(b"x")
    with open(tmp_path / live[1], "ab") as owner:  # a live process holds its segment's lock
        fcntl.flock(owner, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert remove_stale(tmp_path) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(live + other)
    # once the owner is gone, its segment is stale too
    assert remove_stale(tmp_path) == 2
    assert remove_stale(tmp_path / "missing") == 0
