"""Test-session environment: DDS stays on this host, and each run gets its own domain."""

import os
import tempfile

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
# the project's default transport (UDP on the loopback) for the test process's own peers too:
# a peer on shared memory would make the nodes open shared-memory ports again
from vs_common.transport import default_transport  # noqa: E402

default_transport(os.environ)
# hypothesis keeps its cache of the code's constants outside the tree (the tests use no database)
os.environ.setdefault(
    "HYPOTHESIS_STORAGE_DIRECTORY", os.path.join(tempfile.gettempdir(), "vs-hypothesis")
)
