"""Compiled evaluation of the field source at the swimmer.

``FieldSpec`` packs any record of :mod:`mtbsim.model.field_params` into arrays;
``field_at`` evaluates it at time ``t`` and lab point ``p``.
"""

from typing import NamedTuple

import numpy as np

from mtbsim.model.field_params import FieldSource, FixedMagnet, RotatingField, UniformField
from mtbsim.physics.jit import njit
from mtbsim.physics.magnet import magnet_field_in_lab
from mtbsim.physics.typing import FloatArray

NONE, UNIFORM, ROTATING, MAGNET = 0, 1, 2, 3


class FieldSpec(NamedTuple):
    """Flat description of a field source (SI)."""

    kind: int
    times: np.ndarray
    vectors: np.ndarray
    rotation: np.ndarray
    centre: np.ndarray
    R_mag: np.ndarray
    dimension: np.ndarray
    magnetization: np.ndarray
    background: np.ndarray


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation about lab +z by ``yaw`` rad."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_field_spec(field: FieldSource) -> FieldSpec:
    """Pack a field record into a :class:`FieldSpec`."""
    empty1, empty3 = np.zeros(1), np.zeros((1, 3))
    spec = dict(kind=NONE, times=empty1, vectors=empty3, rotation=np.zeros(3),
                centre=np.zeros(3), R_mag=np.eye(3), dimension=np.ones(3),
                magnetization=np.zeros(3),
                background=np.array(getattr(field, "background", (0.0, 0.0, 0.0)), float))
    if isinstance(field, UniformField):
        spec.update(kind=UNIFORM, times=np.array(field.times, float),
                    vectors=np.array(field.vectors, float))
    elif isinstance(field, RotatingField):
        spec.update(kind=ROTATING,
                    rotation=np.array([field.magnitude, field.rate, field.start_angle]))
    elif isinstance(field, FixedMagnet):
        spec.update(kind=MAGNET, centre=np.array(field.centre, float),
                    R_mag=yaw_matrix(field.yaw),
                    dimension=np.array(field.magnet.dimension, float),
                    magnetization=np.array(field.magnet.magnetization, float))
    return FieldSpec(**spec)


@njit(cache=True, error_model="numpy", inline="always")
def field_at(t: float, p: FloatArray, spec: FieldSpec, B: FloatArray, G: FloatArray) -> None:
    """Field ``B`` (T) and gradient ``G`` (T/m, ``G[i,j] = dB_i/dx_j``) at lab point ``p``.

    Uniform and rotating fields have zero gradient; a fixed magnet uses the exact
    cuboid field (eq. 5) in its own frame. The constant ``spec.background`` is added.
    """
    if spec.kind == MAGNET:
        magnet_field_in_lab(p, spec.centre, spec.R_mag, spec.dimension,
                            spec.magnetization, B, G)
        for i in range(3):
            B[i] += spec.background[i]
        return
    for i in range(3):
        B[i] = spec.background[i]
        for j in range(3):
            G[i, j] = 0.0
    if spec.kind == UNIFORM:
        k = 0
        while k + 1 < spec.times.shape[0] and t >= spec.times[k + 1]:
            k += 1
        for i in range(3):
            B[i] += spec.vectors[k, i]
    elif spec.kind == ROTATING:
        angle = spec.rotation[2] + spec.rotation[1] * t
        B[0] += spec.rotation[0] * np.cos(angle)
        B[1] += spec.rotation[0] * np.sin(angle)
