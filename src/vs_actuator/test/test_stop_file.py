from vs_actuator.stop_file import StopFile


def test_a_stop_written_is_read_back_until_cleared(tmp_path):
    f = StopFile(tmp_path / "actuator.stop")
    assert f.read() is None
    assert f.write("service", "pendant") is None
    assert StopFile(tmp_path / "actuator.stop").read() == ("service", "pendant")  # a new process
    assert f.clear() is None and f.read() is None
    assert f.clear() is None  # nothing to clear


def test_an_unreadable_file_is_still_a_stop(tmp_path):
    (tmp_path / "actuator.stop").write_text("{not json")
    source, why = StopFile(tmp_path / "actuator.stop").read() or ("", "")
    assert source == "unknown" and "unreadable" in why


def test_without_a_path_nothing_is_kept(tmp_path):
    f = StopFile(None)
    assert f.write("topic", "") is None and f.read() is None and f.clear() is None


def test_a_file_that_cannot_be_written_says_why(tmp_path):
    why = StopFile(tmp_path / "missing" / "actuator.stop").write("topic", "")
    assert why is not None and "stop file" in why
