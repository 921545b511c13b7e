"""saropt.io.atomic: what a killed run left is cleaned by the next write of the same file
(issue 16 item 7), and nothing else is touched."""

from saropt.io.atomic import atomic_path, scratch_folder, write_json


def test_a_rewrite_removes_the_stale_temporaries_of_its_own_destination_only(tmp_path):
    stale = tmp_path / ".sar.json.k1ll3d.part.json"        # a SIGKILLed write of sar.json
    sidecar = tmp_path / ".sar.json.k1ll3d.part.json.aux.xml"
    other = tmp_path / ".sar.rpc.json.w0rk1ng.part.json"   # another file's write in progress
    for f in (stale, sidecar, other):
        f.write_text("x")
    write_json(tmp_path / "sar.json", {"a": 1})
    assert (tmp_path / "sar.json").read_text().strip().startswith("{")
    assert not stale.exists() and not sidecar.exists()
    assert other.exists()


def test_a_failed_write_leaves_neither_destination_nor_temporary(tmp_path):
    try:
        with atomic_path(tmp_path / "height.tif") as tmp:
            tmp.write_text("half")
            raise OSError(28, "No space left on device")
    except OSError:
        pass
    assert list(tmp_path.iterdir()) == []


def test_scratch_folder_removes_stale_folders_of_its_name(tmp_path):
    (tmp_path / ".r000_c000.dead").mkdir()
    (tmp_path / ".r000_c000.dead" / "sar.tif").write_text("x")
    (tmp_path / ".r000_c001.busy").mkdir()                 # another tile's, running
    with scratch_folder(tmp_path, "r000_c000") as tmp:
        assert tmp.is_dir() and tmp.name.startswith(".r000_c000.")
        assert not (tmp_path / ".r000_c000.dead").exists()
    assert not tmp.exists()
    assert (tmp_path / ".r000_c001.busy").exists()


def test_written_files_honour_the_umask(tmp_path):
    """Issue 17 item 4: results are readable by others as a plain open() would make them
    (mkstemp alone gives 0600)."""
    import os

    old = os.umask(0o022)
    try:
        write_json(tmp_path / "a.json", {"a": 1})
        assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o644
        os.umask(0o077)
        write_json(tmp_path / "b.json", {"a": 1})
        assert (tmp_path / "b.json").stat().st_mode & 0o777 == 0o600
    finally:
        os.umask(old)
