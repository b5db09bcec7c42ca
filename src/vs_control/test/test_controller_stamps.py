"""Which centroids the controller refuses to servo on, by their stamps."""

from vs_control.controller_node import stamp_refusal


def test_future_out_of_order_and_restarted_stamps():
    assert stamp_refusal(10.0, 10.0, 9.99) is None  # the next frame
    assert stamp_refusal(10.05, 10.0, 9.99) is None  # a skew within the tolerance
    assert stamp_refusal(1e9, 10.0, 9.99) == "from the future"
    assert stamp_refusal(9.95, 10.0, 9.99) == "out of order"
    assert stamp_refusal(0.01, 0.02, 9.99) == "restart"  # sim time from 0 again
    assert stamp_refusal(10.0, 10.0, None) is None  # the first
