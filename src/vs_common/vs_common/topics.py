"""The one table of the graph's topics and services: relative name, type, default QoS.

Names are relative: a node in namespace /left resolves `tracker/centroid` to
/left/tracker/centroid, so `--ros-args -r __ns:=/left` (or `vs launch --namespace /left`) moves a
whole graph. `/diagnostics` stays absolute (one aggregator for the stack; each status names its
node's fully qualified name). The nodes, the recorder, the analysis and the launcher all read
this table (DESIGN.md section 4).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    """A topic of the graph: relative name, message type ('pkg/msg/Name'), the QoS profile
    (vs_common.qos) its subscribers use by default, and whether it carries one message per
    frame (gaps between stamps are missing frames)."""

    name: str
    msgtype: str
    qos: str
    per_frame: bool = False
    truth: bool = False  # the simulator's ground truth

    @property
    def absolute(self) -> str:
        """The name in the root namespace, as a bag recorded there holds it."""
        return "/" + self.name


IMAGE = Topic("camera/image_raw", "sensor_msgs/msg/Image", "reliable", per_frame=True)
CAMERA_INFO = Topic("camera/camera_info", "sensor_msgs/msg/CameraInfo", "reliable")
CENTROID = Topic("tracker/centroid", "geometry_msgs/msg/PointStamped", "sensor_data", True)
COMMAND = Topic("control/command", "sensor_msgs/msg/JointState", "sensor_data", True)
REFERENCE = Topic("control/reference", "geometry_msgs/msg/PointStamped", "latched")
REFERENCE_ACTIVE = Topic("control/reference_active", "geometry_msgs/msg/PointStamped", "latched")
ENCODER = Topic("actuator/encoder", "sensor_msgs/msg/JointState", "sensor_data", True)
APPLIED = Topic("actuator/applied", "sensor_msgs/msg/JointState", "sensor_data")
ACTUATOR_STATE = Topic("actuator/state", "diagnostic_msgs/msg/DiagnosticStatus", "latched")
ESTOP = Topic("actuator/estop", "std_msgs/msg/Bool", "reliable")
IDENT_REFERENCE = Topic("ident/reference", "sensor_msgs/msg/JointState", "sensor_data")
DRIVE = Topic("sim/drive", "sensor_msgs/msg/JointState", "best_effort")
TRUE_POSITION = Topic("sim/true_position", "sensor_msgs/msg/JointState", "reliable", truth=True)
TRUE_PIXEL = Topic("sim/true_pixel", "geometry_msgs/msg/PointStamped", "reliable", truth=True)
EXPOSURE_MEAN = Topic("sim/exposure_mean", "geometry_msgs/msg/PointStamped", "reliable", truth=True)
RECORDER_READY = Topic("vs/recorder_ready", "std_msgs/msg/Empty", "reliable")
IDENT_RESULT = Topic("ident/result", "std_msgs/msg/String", "latched")
# the identification's plan as JSON (signal, lines, periods, realisations): the analysis reads it
IDENT_PLAN = Topic("ident/plan", "std_msgs/msg/String", "latched")
CALIBRATE_RESULT = Topic("calibrate/result", "std_msgs/msg/String", "latched")
# the stamp of an experiment's last frame (ident, calibrate): the sim ends the run there
LAST_FRAME = Topic("vs/last_frame", "builtin_interfaces/msg/Time", "latched")
# the servo's excitation as JSON (vs_control.excitation metadata and its first frame's stamp)
EXCITATION = Topic("control/excitation", "std_msgs/msg/String", "latched")
# the model the controller is designed on, as model-file YAML (vs_model.modelfile)
DESIGN_MODEL = Topic("control/design_model", "std_msgs/msg/String", "latched")
# the model the monitor offers once the design model no longer fits, as model-file YAML
MODEL_OFFER = Topic("monitor/model_offer", "std_msgs/msg/String", "latched")
DIAGNOSTICS = "/diagnostics"  # absolute: the stack's aggregator

TOPICS: tuple[Topic, ...] = (
    IMAGE,
    CAMERA_INFO,
    CENTROID,
    COMMAND,
    REFERENCE,
    REFERENCE_ACTIVE,
    ENCODER,
    APPLIED,
    ACTUATOR_STATE,
    ESTOP,
    IDENT_REFERENCE,
    DRIVE,
    TRUE_POSITION,
    TRUE_PIXEL,
    EXPOSURE_MEAN,
    RECORDER_READY,
    IDENT_RESULT,
    IDENT_PLAN,
    CALIBRATE_RESULT,
    LAST_FRAME,
    EXCITATION,
    DESIGN_MODEL,
    MODEL_OFFER,
)
BY_NAME = {t.name: t for t in TOPICS}

# services (std_srvs/srv/Trigger), relative
EMERGENCY_STOP = "actuator/emergency_stop"
RESET = "actuator/reset"
IDENT_START = "ident/start"
CALIBRATE_START = "calibrate/start"
LOAD_OFFERED_MODEL = "control/load_offered_model"  # std_srvs/Trigger: redesign on the offer


def relative(name: str) -> str:
    """`name` without a leading slash (a topic of the table given either way)."""
    return name.lstrip("/")


def in_namespace(name: str, namespace: str) -> str:
    """The absolute name of relative `name` in `namespace` ('/' or '/left')."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{relative(name)}"
