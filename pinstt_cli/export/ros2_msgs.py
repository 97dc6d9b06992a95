"""The ROS 2 message definitions a ``--to ros2`` log carries (``ros2msg`` schemas).

Copied field for field from ROS 2's common_interfaces and rcl_interfaces (Humble; Jazzy's
wire layout of these types is the same, it only adds the constant ARROW_STRIP to Marker),
without comments, in the form rosbag2 writes into MCAP schemas: the type's own fields, then
every type it uses after a line of 80 '=' and ``MSG: package/Type``. tests/test_export.py
checks each against rosbags' own definitions of the same types.
"""

from __future__ import annotations

SEPARATOR = "=" * 80

_TYPES = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec",
    "builtin_interfaces/Duration": "int32 sec\nuint32 nanosec",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "std_msgs/ColorRGBA": "float32 r\nfloat32 g\nfloat32 b\nfloat32 a",
    "std_msgs/MultiArrayDimension": "string label\nuint32 size\nuint32 stride",
    "std_msgs/MultiArrayLayout": "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset",
    "std_msgs/Float64MultiArray": "std_msgs/MultiArrayLayout layout\nfloat64[] data",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\ngeometry_msgs/Pose pose",
    "nav_msgs/Path": "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses",
    "sensor_msgs/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data",
    "visualization_msgs/UVCoordinate": "float32 u\nfloat32 v",
    "visualization_msgs/MeshFile": "string filename\nuint8[] data",
    "visualization_msgs/Marker": "\n".join(
        [
            "int32 ARROW=0",
            "int32 CUBE=1",
            "int32 SPHERE=2",
            "int32 CYLINDER=3",
            "int32 LINE_STRIP=4",
            "int32 LINE_LIST=5",
            "int32 CUBE_LIST=6",
            "int32 SPHERE_LIST=7",
            "int32 POINTS=8",
            "int32 TEXT_VIEW_FACING=9",
            "int32 MESH_RESOURCE=10",
            "int32 TRIANGLE_LIST=11",
            "int32 ADD=0",
            "int32 MODIFY=0",
            "int32 DELETE=2",
            "int32 DELETEALL=3",
            "std_msgs/Header header",
            "string ns",
            "int32 id",
            "int32 type",
            "int32 action",
            "geometry_msgs/Pose pose",
            "geometry_msgs/Vector3 scale",
            "std_msgs/ColorRGBA color",
            "builtin_interfaces/Duration lifetime",
            "bool frame_locked",
            "geometry_msgs/Point[] points",
            "std_msgs/ColorRGBA[] colors",
            "string texture_resource",
            "sensor_msgs/CompressedImage texture",
            "visualization_msgs/UVCoordinate[] uv_coordinates",
            "string text",
            "string mesh_resource",
            "visualization_msgs/MeshFile mesh_file",
            "bool mesh_use_embedded_materials",
        ]
    ),
    "visualization_msgs/MarkerArray": "visualization_msgs/Marker[] markers",
}

BUILTIN = {
    "bool",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "float32",
    "float64",
    "string",
    "byte",
    "char",
}


def _uses(name: str) -> list[str]:
    out = []
    for line in _TYPES[name].splitlines():
        kind = line.split()[0].split("[")[0]
        if "=" in line.split()[0] or kind in BUILTIN:
            continue
        out.append(kind if "/" in kind else f"{name.split('/')[0]}/{kind}")
    return out


def _closure(name: str) -> list[str]:
    """Every type ``name`` uses, depth first, each once, in first-use order."""
    seen: list[str] = []

    def visit(n: str) -> None:
        for dep in _uses(n):
            if dep not in seen:
                seen.append(dep)
                visit(dep)

    visit(name)
    return seen


def msgdef(datatype: str) -> str:
    """The schema text of ``datatype`` ("nav_msgs/msg/Path" or "nav_msgs/Path")."""
    pkg, _, name = datatype.replace("/msg/", "/").partition("/")
    key = f"{pkg}/{name}"
    parts = [_TYPES[key]]
    for dep in _closure(key):
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{_TYPES[dep]}")
    return "\n".join(parts) + "\n"


PATH = "nav_msgs/msg/Path"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
SPHERE, CUBE, CYLINDER = 2, 1, 3
