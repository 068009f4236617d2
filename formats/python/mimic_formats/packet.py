"""Stream packets (``MIMC``): one frame of live results per UDP datagram."""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from . import _check as C
from .atomic import atomic_write_bytes
from .errors import FormatError

__all__ = [
    "Packet",
    "encode_packet",
    "decode_packet",
    "read_packet",
    "write_packet",
    "packet_size",
    "MAGIC",
    "MAX_POINTS",
    "MAX_MODES",
]

MAGIC = b"MIMC"
MAX_POINTS = 4096
MAX_MODES = 256
_HEAD = struct.Struct("<4sHHIdHHf4f")  # 44 bytes: offsets 0 .. 43
FLAG_SUCCESS = 1
FLAG_POSE = 2


def packet_size(n: int, m: int) -> int:
    """Bytes of a packet with n points and m coefficients: ``48 + 9n + 4m``.

    Examples
    --------
    >>> packet_size(38, 10)
    430
    """
    return 48 + 9 * n + 4 * m


@dataclass
class Packet:
    """One frame of results.

    Attributes
    ----------
    sequence : int
        u32, wraps.
    timestamp : float
        Seconds since the stream started.
    success, pose_valid : bool
        Flag bits 0 and 1.
    confidence : float
        In [0, 1].
    pose : numpy.ndarray, float32 (4,)
        x, y, scale, roll.
    points : numpy.ndarray, float32 (n, 2)
    e : numpy.ndarray, float32 (m,)
    p : numpy.ndarray, float64 (n,)
        Per-point confidence in [0, 1]; sent as round(p * 255), so it reads back
        as a multiple of 1/255.

    Examples
    --------
    >>> pk = Packet(7, 0.5, True, False, 0.9, np.zeros(4), np.zeros((38, 2)), np.zeros(10), np.ones(38))
    >>> len(encode_packet(pk))
    430
    """

    sequence: int
    timestamp: float
    success: bool
    pose_valid: bool
    confidence: float
    pose: np.ndarray
    points: np.ndarray
    e: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    p: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(np.asarray(self.points).shape[0])

    @property
    def m(self) -> int:
        return int(np.asarray(self.e).size)


def encode_packet(pk: Packet, where: str = "<packet>") -> bytes:
    """Encode a packet (little-endian, CRC-32 last).

    Raises
    ------
    FormatError
        Counts out of range, non-finite floats, confidences outside [0, 1].

    Examples
    --------
    >>> pk = Packet(1, 0.0, True, True, 1.0, np.array([1, 2, 3, 0]), np.zeros((2, 2)), np.zeros(0), np.zeros(2))
    >>> decode_packet(encode_packet(pk)).pose.tolist()
    [1.0, 2.0, 3.0, 0.0]
    """
    pts = np.asarray(pk.points, dtype=np.float32)
    n = pts.shape[0] if pts.ndim == 2 and pts.shape[1] == 2 else -1
    if not 1 <= n <= MAX_POINTS:
        raise FormatError(where, "n", f"(n, 2) points with 1 <= n <= {MAX_POINTS}", str(pts.shape))
    e = np.asarray(pk.e, dtype=np.float32).reshape(-1)
    m = e.size
    if m > MAX_MODES:
        raise FormatError(where, "m", f"0 .. {MAX_MODES}", str(m))
    p = np.ones(n) if pk.p is None else np.asarray(pk.p, dtype=np.float64).reshape(-1)
    if p.shape != (n,) or not np.all((p >= 0) & (p <= 1)):
        raise FormatError(where, "p", f"{n} confidences in [0, 1]", str(p.tolist())[:40])
    pose = np.asarray(pk.pose, dtype=np.float32).reshape(-1)
    if pose.shape != (4,):
        raise FormatError(where, "pose", "4 floats", str(pose.shape))
    seq = int(pk.sequence)
    if not 0 <= seq < 2**32:
        raise FormatError(where, "sequence", "a u32", str(seq))
    flags = (FLAG_SUCCESS if pk.success else 0) | (FLAG_POSE if pk.pose_valid else 0)
    body = _HEAD.pack(MAGIC, 1, flags, seq, float(pk.timestamp), n, m, float(pk.confidence), *pose.tolist())
    body += pts.astype("<f4").tobytes() + e.astype("<f4").tobytes()
    body += np.rint(p * 255).astype(np.uint8).tobytes()
    data = body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)
    decode_packet(data, where)  # the same checks as the receiver
    return data


def decode_packet(data: bytes, where: str = "<packet>") -> Packet:
    """Decode and check one packet: length, magic, version, flags, counts, CRC, floats.

    Parameters
    ----------
    data : bytes
    where : str
        Name for error messages (a file name, or ``"udp from host:port"``).

    Raises
    ------
    FormatError
        The field it names is the first one found wrong, in the order above.

    Examples
    --------
    >>> decode_packet(b"MIMC")
    Traceback (most recent call last):
    ...
    mimic_formats.errors.FormatError: <packet>: field 'length': expected at least 48 bytes, found 4
    """
    data = bytes(data)
    if len(data) < 48:
        raise FormatError(where, "length", "at least 48 bytes", str(len(data)))
    magic, ver, flags, seq, ts, n, m, conf, *pose = _HEAD.unpack_from(data, 0)
    if magic != MAGIC:
        raise FormatError(where, "magic", "MIMC", repr(magic))
    if ver != 1:
        raise FormatError(where, "version", "1", str(ver))
    if flags & ~(FLAG_SUCCESS | FLAG_POSE):
        raise FormatError(where, "flags", "only bits 0 and 1 set", f"0x{flags:04x}")
    if not 1 <= n <= MAX_POINTS:
        raise FormatError(where, "n", f"1 .. {MAX_POINTS}", str(n))
    if not 0 <= m <= MAX_MODES:
        raise FormatError(where, "m", f"0 .. {MAX_MODES}", str(m))
    size = packet_size(n, m)
    if len(data) != size:
        raise FormatError(where, "length", f"48 + 9n + 4m = {size} bytes (n = {n}, m = {m})", str(len(data)))
    (crc,) = struct.unpack_from("<I", data, size - 4)
    want = zlib.crc32(data[: size - 4]) & 0xFFFFFFFF
    if crc != want:
        raise FormatError(where, "crc", f"0x{want:08x}", f"0x{crc:08x}")
    if not np.isfinite(ts):
        raise FormatError(where, "timestamp", "a finite number", repr(ts))
    if not (np.isfinite(conf) and 0 <= conf <= 1):
        raise FormatError(where, "confidence", "a value in [0, 1]", repr(conf))
    pose_a = np.array(pose, dtype=np.float32)
    if not np.all(np.isfinite(pose_a)):
        raise FormatError(where, "pose", "finite numbers", str(pose_a.tolist()))
    pts = np.frombuffer(data, dtype="<f4", count=2 * n, offset=44).reshape(n, 2).astype(np.float32)
    if not np.all(np.isfinite(pts)):
        i = int(np.argwhere(~np.isfinite(pts))[0][0])
        raise FormatError(where, f"points[{i}]", "finite numbers", str(pts[i].tolist()))
    e = np.frombuffer(data, dtype="<f4", count=m, offset=44 + 8 * n).astype(np.float32)
    if not np.all(np.isfinite(e)):
        i = int(np.argwhere(~np.isfinite(e))[0][0])
        raise FormatError(where, f"e[{i}]", "a finite number", repr(float(e[i])))
    p = np.frombuffer(data, dtype=np.uint8, count=n, offset=44 + 8 * n + 4 * m).astype(np.float64) / 255.0
    return Packet(
        seq, float(ts), bool(flags & FLAG_SUCCESS), bool(flags & FLAG_POSE), float(np.float32(conf)), pose_a, pts, e, p
    )


def read_packet(path) -> Packet:
    """Read one packet saved as a file (``.bin``).

    Examples
    --------
    >>> import tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), "p.bin")
    >>> write_packet(f, Packet(3, 1.0, True, False, 0.5, np.zeros(4), np.ones((38, 2)), np.zeros(10)))
    >>> read_packet(f).sequence
    3
    """
    return decode_packet(C.read_bytes(path), C.pname(path))


def write_packet(path, pk: Packet) -> None:
    """Write one packet to a file, atomically.

    Examples
    --------
    See :func:`read_packet`.
    """
    atomic_write_bytes(path, encode_packet(pk, C.pname(path)))
