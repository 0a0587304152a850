"""ROS 2 message definitions (``ros2msg``) of the types murkit writes into MCAP files.

The standard types (``tf2_msgs``, ``nav_msgs``, ``geometry_msgs``, ``std_msgs``, ``rcl_interfaces``) come from
the ROS 2 Humble type store that ships with ``rosbags``, written out in the form rosbag2 stores in MCAP
schema records: the type, then each nested type after a line of 80 ``=`` and ``MSG: pkg/Type``.

``foxglove_msgs/msg/SceneUpdate`` is not in that store; its field list is that of the ``foxglove_msgs`` ROS 2
package (foxglove-sdk, ``ros/src/foxglove_msgs/ros2``; MIT licence), comments left out. Foxglove decodes a
``ros2msg`` channel with the definition stored in the file, and its 3-D panel reads the fields by name.
"""

from __future__ import annotations

from functools import cache

TF_MESSAGE = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
LOG = "rcl_interfaces/msg/Log"
SCENE_UPDATE = "foxglove_msgs/msg/SceneUpdate"

STANDARD_TYPES: tuple[str, ...] = (
    TF_MESSAGE,
    ODOMETRY,
    WRENCH_STAMPED,
    POSE_STAMPED,
    FLOAT64_MULTI_ARRAY,
    LOG,
)
"""Types whose definitions come from the rosbags ROS 2 Humble type store."""

LOG_INFO: int = 20
"""``rcl_interfaces/msg/Log`` level INFO."""

LOG_WARN: int = 30
"""``rcl_interfaces/msg/Log`` level WARN."""

SCENE_ENTITY_DELETION_MATCHING_ID: int = 0
"""``foxglove_msgs/msg/SceneEntityDeletion`` type: delete the entity with the given id."""

LINE_STRIP: int = 0
"""``foxglove_msgs/msg/LinePrimitive`` type: points joined in order."""

_SEP = "=" * 80

_SCENE_TYPES: tuple[tuple[str, str], ...] = (
    ("foxglove_msgs/SceneEntityDeletion", "builtin_interfaces/Time timestamp\nuint8 type\nstring id"),
    (
        "foxglove_msgs/SceneEntity",
        "builtin_interfaces/Time timestamp\nstring frame_id\nstring id\nbuiltin_interfaces/Duration lifetime\n"
        "bool frame_locked\nfoxglove_msgs/KeyValuePair[] metadata\nfoxglove_msgs/ArrowPrimitive[] arrows\n"
        "foxglove_msgs/CubePrimitive[] cubes\nfoxglove_msgs/SpherePrimitive[] spheres\n"
        "foxglove_msgs/CylinderPrimitive[] cylinders\nfoxglove_msgs/LinePrimitive[] lines\n"
        "foxglove_msgs/TriangleListPrimitive[] triangles\nfoxglove_msgs/TextPrimitive[] texts\n"
        "foxglove_msgs/ModelPrimitive[] models",
    ),
    ("foxglove_msgs/KeyValuePair", "string key\nstring value"),
    (
        "foxglove_msgs/ArrowPrimitive",
        "geometry_msgs/Pose pose\nfloat64 shaft_length\nfloat64 shaft_diameter\nfloat64 head_length\n"
        "float64 head_diameter\nfoxglove_msgs/Color color",
    ),
    (
        "foxglove_msgs/CubePrimitive",
        "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfoxglove_msgs/Color color",
    ),
    (
        "foxglove_msgs/SpherePrimitive",
        "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfoxglove_msgs/Color color",
    ),
    (
        "foxglove_msgs/CylinderPrimitive",
        "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\nfloat64 bottom_scale\nfloat64 top_scale\n"
        "foxglove_msgs/Color color",
    ),
    (
        "foxglove_msgs/LinePrimitive",
        "uint8 type\ngeometry_msgs/Pose pose\nfloat64 thickness\nbool scale_invariant\n"
        "geometry_msgs/Point[] points\nfoxglove_msgs/Color color\nfoxglove_msgs/Color[] colors\nuint32[] indices",
    ),
    (
        "foxglove_msgs/TriangleListPrimitive",
        "geometry_msgs/Pose pose\ngeometry_msgs/Point[] points\nfoxglove_msgs/Color color\n"
        "foxglove_msgs/Color[] colors\nuint32[] indices",
    ),
    (
        "foxglove_msgs/TextPrimitive",
        "geometry_msgs/Pose pose\nbool billboard\nfloat64 font_size\nbool scale_invariant\n"
        "foxglove_msgs/Color color\nstring text",
    ),
    (
        "foxglove_msgs/ModelPrimitive",
        "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nfoxglove_msgs/Color color\nbool override_color\n"
        "string url\nstring media_type\nuint8[] data",
    ),
    ("foxglove_msgs/Color", "float64 r\nfloat64 g\nfloat64 b\nfloat64 a"),
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec"),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec"),
    ("geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z"),
    ("geometry_msgs/Quaternion", "float64 x\nfloat64 y\nfloat64 z\nfloat64 w"),
)


def _scene_update_msgdef() -> str:
    head = "foxglove_msgs/SceneEntityDeletion[] deletions\nfoxglove_msgs/SceneEntity[] entities\n"
    return head + "".join(f"{_SEP}\nMSG: {name}\n{body}\n" for name, body in _SCENE_TYPES)


@cache
def msgdef(datatype: str) -> str:
    """Return the ``ros2msg`` schema text of one of the types above.

    Parameters
    ----------
    datatype : str
        ``pkg/msg/Type``, one of :data:`STANDARD_TYPES` or :data:`SCENE_UPDATE`.

    Returns
    -------
    str
        The definition with its nested types, as an MCAP ``ros2msg`` schema record holds it.
    """
    if datatype == SCENE_UPDATE:
        return _scene_update_msgdef()
    if datatype not in STANDARD_TYPES:
        raise KeyError(datatype)
    from rosbags.typesys import Stores, get_typestore

    text, _ = get_typestore(Stores.ROS2_HUMBLE).generate_msgdef(datatype, ros_version=2)
    return str(text)
