"""The recorder's losses read back from a bag's metadata."""

from vs_bags.reader import LOST_KEY, recorder_losses
from vs_bags.writer import mcap_writer


def test_losses_written_as_custom_data_are_read_back(tmp_path):
    w = mcap_writer(tmp_path / "bag")
    w.set_custom_data(LOST_KEY, '{"/actuator/encoder": 14, "/control/command": 0}')
    w.close()
    assert recorder_losses(tmp_path / "bag") == {"/actuator/encoder": 14, "/control/command": 0}


def test_a_bag_without_them_gives_none(tmp_path):
    mcap_writer(tmp_path / "bag").close()
    assert recorder_losses(tmp_path / "bag") is None
    assert recorder_losses(tmp_path / "nothing") is None
