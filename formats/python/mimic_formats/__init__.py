"""mimic_formats: readers and writers for every mimic file (see ``formats/SPEC.md``).

Every ``read_*`` validates the whole file and raises :class:`FormatError` (a
``ValueError``) naming the file, the field and the expectation; every ``write_*``
checks what it writes the same way and writes atomically.

Examples
--------
>>> import mimic_formats as mf
>>> mf.builtin_scheme("paper38").n
38
"""

from .atomic import atomic_open, atomic_write_bytes, atomic_write_text
from .character import Character, Imitation, ModelRef, Sketch, Stroke, read_character, slot_names, write_character
from .compare import first_difference
from .enrollment import GABOR_K, GABOR_PHI, GABOR_SIGMA, Enrollment, read_enrollment, write_enrollment
from .errors import FormatError
from .expression_model import ExpressionModel, read_expression_model, write_expression_model
from .fit_features import FitFeatures, read_fit_features, write_fit_features
from .kinds import KINDS, infer_kind, read_any, write_any
from .landmark_map import LandmarkMap, Refinement, read_landmark_map, write_landmark_map
from .packet import Packet, decode_packet, encode_packet, packet_size, read_packet, write_packet
from .points import ImageRef, Points, read_ljson, read_points, read_pts, write_ljson, write_points, write_pts
from .ref68 import Ref68, read_ref68, write_ref68
from .samples import Sample, SampleSet, read_samples, write_samples
from .scheme import (
    BUILTIN_SCHEMES,
    SCHEMES_DIR,
    Scheme,
    SchemeLine,
    SchemePoint,
    builtin_scheme,
    ibug68_to_scheme,
    load_scheme,
    read_scheme,
    scheme_from_dict,
    write_scheme,
)
from .svg import is_svg_path, read_character_svg, write_character_svg
from .track import Track, read_track, write_track

__all__ = [
    "FormatError",
    "atomic_open",
    "atomic_write_bytes",
    "atomic_write_text",
    "BUILTIN_SCHEMES",
    "SCHEMES_DIR",
    "Scheme",
    "SchemeLine",
    "SchemePoint",
    "builtin_scheme",
    "ibug68_to_scheme",
    "load_scheme",
    "read_scheme",
    "scheme_from_dict",
    "write_scheme",
    "ImageRef",
    "Points",
    "read_points",
    "write_points",
    "read_pts",
    "write_pts",
    "read_ljson",
    "write_ljson",
    "Enrollment",
    "read_enrollment",
    "write_enrollment",
    "GABOR_K",
    "GABOR_PHI",
    "GABOR_SIGMA",
    "Sample",
    "SampleSet",
    "read_samples",
    "write_samples",
    "ExpressionModel",
    "read_expression_model",
    "write_expression_model",
    "LandmarkMap",
    "Refinement",
    "FitFeatures",
    "read_fit_features",
    "write_fit_features",
    "read_landmark_map",
    "write_landmark_map",
    "Character",
    "Imitation",
    "ModelRef",
    "Sketch",
    "Stroke",
    "read_character",
    "write_character",
    "slot_names",
    "read_character_svg",
    "write_character_svg",
    "is_svg_path",
    "Track",
    "read_track",
    "write_track",
    "Packet",
    "encode_packet",
    "decode_packet",
    "packet_size",
    "read_packet",
    "write_packet",
    "Ref68",
    "read_ref68",
    "write_ref68",
    "first_difference",
    "KINDS",
    "infer_kind",
    "read_any",
    "write_any",
]
