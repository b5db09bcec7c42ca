"""A recorded bag's images tracked offline with the tracker the graph runs.

A bag recorded with the camera's images but without the tracker's centroids (a rig whose
tracker was not running, or a recording for a tracker setting chosen later) is measured by
running vs_tracker's CentroidTracker on each image, with the same mono8 conversion as the
tracker node, in stamp order. Each centroid carries its image's stamp.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from vs_bags.reader import BagError, Series, match_topics, reading
from vs_bags.typestore import typestore
from vs_tracker.centroid import CentroidTracker, ImageError, TrackerConfig
from vs_tracker.image import image_to_mono8


def track_images(
    bag: str | Path,
    image_topic: str,
    config: TrackerConfig | None = None,
    namespace: str | None = None,
) -> tuple[Series, int]:
    """The centroid x (px) of every image on `image_topic` (NaN where the marker is lost or
    the image cannot be tracked) as a Series, and how many images could not be tracked."""
    store = typestore()
    tracker = CentroidTracker(config or TrackerConfig())
    rows: list[tuple[float, float, float]] = []
    bad = 0
    with reading(bag, "has images that cannot be read") as reader:
        found = match_topics([c.topic for c in reader.connections], [image_topic], namespace)
        conns = [c for c in reader.connections if c.topic == found.get(image_topic)]
        if not conns:
            raise BagError(f"the bag has no {image_topic} images to track")
        msgs = []
        for conn, t_ns, raw in reader.messages(connections=conns):
            msg: Any = store.deserialize_cdr(raw, conn.msgtype)  # rosbags': fields untyped
            st = msg.header.stamp
            msgs.append((st.sec + st.nanosec * 1e-9, t_ns * 1e-9, msg))
        msgs.sort(key=lambda m: m[0])  # the tracker follows the marker frame to frame
        for stamp, received, msg in msgs:
            try:
                c = tracker.update(image_to_mono8(msg))
                x = c.x if not c.lost else math.nan
            except ImageError:
                bad += 1
                x = math.nan
            rows.append((stamp, received, x))
    a = np.array(rows, dtype=float).reshape(-1, 3)
    return Series(a[:, 0], a[:, 1], a[:, 2]), bad
