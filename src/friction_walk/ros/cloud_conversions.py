"""FrictionCloud <-> sensor_msgs/PointCloud2 with the fields of DESIGN.md section 5.

x y z friction_mean friction_quantile are FLOAT32 (rviz colours by any of them), rgb is the packed
FLOAT32 of PCL's PointXYZRGB, material UINT8. Organized clouds keep height x width; points without
data are NaN (is_dense = false), as Multisense publishes them.

Class probabilities. A cloud that carries them (``FrictionCloud.probabilities``, K = 14 classes in
config/materials.yaml order) gets one UINT8 field per material, ``p_<material>`` (``p_asphalt``,
``p_grass``, ..., ``p_wood``: ``PROBABILITY_FIELDS``), holding round(p * 255) clipped to 0..255:
14 bytes a point instead of 56 as float32, at most 1/510 off each probability. A row of zeros is
a point with no probabilities (unknown). Reading them back gives p / 255 as float32; rows then sum
to 1 only within 14/510, which the terrain's renormalization of the sole mixture absorbs. The
fields follow ``material`` (offsets 25..38, point_step 40 instead of 28), so every field an older
reader knows (rviz, the C++ mesh node: x y z friction_quantile by name and offset, any point_step)
keeps its offset; a cloud without probabilities keeps the 28-byte layout. A message lacking any of
the 14 fields reads back with ``probabilities = None`` (an old bag: the planner then takes the
minimum quantile under a sole).
"""

from __future__ import annotations

import numpy as np
import rospy
from sensor_msgs.msg import PointCloud2, PointField

from friction_walk.cloud import FrictionCloud
from friction_walk.materials import load_materials
from friction_walk.ros.conversions import MessageError

#: the UINT8 probability fields, in class id order (p_<material name>)
PROBABILITY_FIELDS = tuple(f"p_{name}" for name in load_materials().names)
_K = len(PROBABILITY_FIELDS)
_BASE = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<f4"), ("friction_mean", "<f4"),
         ("friction_quantile", "<f4"), ("material", "u1")]
_DTYPE = np.dtype([*_BASE, ("pad", "u1", 3)])  # 28 bytes
_P_OFFSET = 25  # the first p_* byte, right after material
_DTYPE_P = np.dtype([*_BASE, ("p", "u1", _K), ("pad", "u1", (-(_P_OFFSET + _K)) % 4)])  # 40 bytes
_FIELDS = [PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
           PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
           PointField(name="z", offset=8, datatype=PointField.FLOAT32, count=1),
           PointField(name="rgb", offset=12, datatype=PointField.FLOAT32, count=1),
           PointField(name="friction_mean", offset=16, datatype=PointField.FLOAT32, count=1),
           PointField(name="friction_quantile", offset=20, datatype=PointField.FLOAT32, count=1),
           PointField(name="material", offset=24, datatype=PointField.UINT8, count=1)]
_FIELDS_P = _FIELDS + [PointField(name=n, offset=_P_OFFSET + k, datatype=PointField.UINT8, count=1)
                       for k, n in enumerate(PROBABILITY_FIELDS)]
assert _DTYPE_P.fields["p"][1] == _P_OFFSET
_NP = {PointField.FLOAT32: "<f4", PointField.UINT8: "u1", PointField.UINT32: "<u4", PointField.FLOAT64: "<f8",
       PointField.INT32: "<i4", PointField.UINT16: "<u2", PointField.INT16: "<i2", PointField.INT8: "i1"}
REQUIRED = ("x", "y", "z", "friction_quantile")


def _pack_rgb(rgb: np.ndarray) -> np.ndarray:
    u = (rgb[..., 0].astype(np.uint32) << 16) | (rgb[..., 1].astype(np.uint32) << 8) | rgb[..., 2].astype(np.uint32)
    return u.view(np.float32)


def quantize_probabilities(p: np.ndarray) -> np.ndarray:
    """Probabilities as the message's bytes: round(p * 255) (halves up) clipped to 0..255, NaN -> 0
    (in place on one float32 copy: the 14 x 139k values of a camera frame take 2-3 ms)."""
    x = np.multiply(p, np.float32(255.0), dtype=np.float32)
    x += np.float32(0.5)
    np.clip(x, np.float32(0.0), np.float32(255.0), out=x)
    x[np.isnan(x)] = 0.0
    return x.astype(np.uint8)


def cloud_to_msg(cloud: FrictionCloud, stamp: rospy.Time | None = None) -> PointCloud2:
    shape = cloud.xyz.shape[:-1]
    probs = cloud.probabilities
    if probs is not None and probs.shape[-1] != _K:
        raise MessageError(f"the cloud's probabilities are over {probs.shape[-1]} classes; /friction/cloud "
                           f"carries the {_K} of config/materials.yaml")
    dtype = _DTYPE if probs is None else _DTYPE_P
    arr = np.zeros(int(np.prod(shape)), dtype)
    xyz = cloud.xyz.reshape(-1, 3)
    arr["x"], arr["y"], arr["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    arr["rgb"] = _pack_rgb(cloud.rgb.reshape(-1, 3))
    arr["friction_mean"] = cloud.friction_mean.reshape(-1)
    arr["friction_quantile"] = cloud.friction_quantile.reshape(-1)
    arr["material"] = cloud.material.reshape(-1)
    if probs is not None:
        arr["p"] = quantize_probabilities(probs.reshape(-1, _K))
    h, w = (shape[0], shape[1]) if len(shape) == 2 else (1, shape[0])
    msg = PointCloud2(height=h, width=w, fields=_FIELDS if probs is None else _FIELDS_P, is_bigendian=False,
                      point_step=dtype.itemsize, row_step=dtype.itemsize * w, data=arr.tobytes(),
                      is_dense=bool(np.isfinite(xyz).all()))
    msg.header.stamp = stamp if stamp is not None else rospy.Time.from_sec(cloud.stamp)
    msg.header.frame_id = cloud.frame_id
    return msg


def cloud_array(msg: PointCloud2, required: tuple[str, ...]) -> np.ndarray:
    """The points of any PointCloud2 as a structured array, (height, width) if organized, else
    (width,), with one field per PointField of a known type; ``MessageError`` if a ``required``
    field is missing, the cloud is empty or its data does not fit its size."""
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in required if n not in fields]
    if missing:
        raise MessageError(f"cloud lacks the fields {missing}; it has {sorted(fields)}")
    n = msg.width * msg.height
    if n == 0:
        raise MessageError("empty cloud (0 points)")
    if len(msg.data) < msg.row_step * msg.height or msg.point_step * msg.width > msg.row_step:
        raise MessageError(f"cloud data of {len(msg.data)} bytes does not fit {msg.width}x{msg.height} points "
                           f"of {msg.point_step} bytes")
    names, formats, offsets = [], [], []
    for name, f in fields.items():
        if f.datatype not in _NP:
            continue
        names.append(name)
        formats.append(_NP[f.datatype].replace("<", ">" if msg.is_bigendian else "<"))
        offsets.append(f.offset)
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step})
    rows = np.frombuffer(msg.data, np.uint8, count=msg.row_step * msg.height).reshape(msg.height, msg.row_step)
    arr = np.ascontiguousarray(rows[:, :msg.point_step * msg.width]).view(dtype).reshape(msg.height, msg.width)
    return arr.reshape((msg.height, msg.width) if msg.height > 1 else (msg.width,))


def _probabilities(msg: PointCloud2, arr: np.ndarray) -> np.ndarray | None:
    """The (..., K) float32 probabilities of the p_* fields (p / 255), None unless all K are there."""
    fields = {f.name: f for f in msg.fields}
    if not all(n in fields for n in PROBABILITY_FIELDS):
        return None
    bad = [n for n in PROBABILITY_FIELDS if fields[n].datatype != PointField.UINT8]
    if bad:
        raise MessageError(f"cloud fields {bad} are not UINT8 (probability * 255)")
    offsets = [fields[n].offset for n in PROBABILITY_FIELDS]
    if offsets == list(range(offsets[0], offsets[0] + _K)):  # one block, as cloud_to_msg writes it: one copy
        h, w = msg.height, msg.width
        rows = np.frombuffer(msg.data, np.uint8, count=msg.row_step * h).reshape(h, msg.row_step)
        block = rows[:, :msg.point_step * w].reshape(h, w, msg.point_step)[:, :, offsets[0]:offsets[0] + _K]
        p = block.reshape((*arr.shape, _K)).astype(np.float32)
    else:
        p = np.stack([arr[n] for n in PROBABILITY_FIELDS], axis=-1).astype(np.float32)
    p *= np.float32(1.0 / 255.0)
    return p


def msg_to_cloud(msg: PointCloud2) -> FrictionCloud:
    """A FrictionCloud from any PointCloud2 with at least x y z friction_quantile (others optional;
    the class probabilities when all the p_* fields are there, see the module docstring)."""
    fields = {f.name for f in msg.fields}
    arr = cloud_array(msg, REQUIRED)
    shape = arr.shape
    xyz = np.stack([arr["x"], arr["y"], arr["z"]], axis=-1).astype(np.float32)
    if "rgb" in fields:
        u = np.ascontiguousarray(arr["rgb"]).view(np.uint32) if arr["rgb"].dtype.kind == "f" else arr["rgb"].astype(np.uint32)
        rgb = np.stack([(u >> 16) & 255, (u >> 8) & 255, u & 255], axis=-1).astype(np.uint8)
    else:
        rgb = np.zeros((*shape, 3), np.uint8)
    q = arr["friction_quantile"].astype(np.float32)
    mean = arr["friction_mean"].astype(np.float32) if "friction_mean" in fields else q.copy()
    material = arr["material"].astype(np.uint8) if "material" in fields else np.full(shape, 255, np.uint8)
    return FrictionCloud(xyz, rgb, material, mean, q, msg.header.frame_id, msg.header.stamp.to_sec(),
                         _probabilities(msg, arr))
