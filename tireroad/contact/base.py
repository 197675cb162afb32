"""The contact patch: what a contact method hands the Fiala model (Chrono's contact frame).

A contact method turns wheel poses (centre, spin axis) and a `Road` into one
`ContactPatch` per wheel, batched over N wheels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ContactPatch:
    """Contact of N wheels with the road.

    Attributes
    ----------
    point : ndarray (N, 3), m
        Contact point in the world frame (on the effective road plane).
    normal : ndarray (N, 3)
        Unit effective road normal, pointing up.
    penetration : ndarray (N,), m, >= 0
        Tire deflection along ``normal``; 0 out of contact.
    in_contact : ndarray (N,), bool
    mu : ndarray (N,)
        Road friction scale at the patch (multiplies UMIN/UMAX).
    on_road : ndarray (N,), bool
        False when the wheel is off the road (mesh edge, CRG end): no force then.
    effective_height, forward_slope, camber_slope : ndarray (N,)
        The method's effective road plane under the wheel: height (m) at the
        point, dz/dx along the wheel heading, dz/dy along the spin axis.
    volume : ndarray (N,), m^3
        Tire–road intersection volume (equivalent volume method; 0 otherwise).
    clamped : ndarray (N,), bool
        True where the final `guard` had to correct the method's answer (penetration
        beyond the rigid tire's overlap, contact point outside the footprint, a normal
        that was not finite): the method failed there, and a monitor should say so.
    """

    point: np.ndarray
    normal: np.ndarray
    penetration: np.ndarray
    in_contact: np.ndarray
    mu: np.ndarray
    on_road: np.ndarray
    effective_height: np.ndarray
    forward_slope: np.ndarray
    camber_slope: np.ndarray
    volume: np.ndarray = field(default=None)
    clamped: np.ndarray = field(default=None)

    def __post_init__(self):
        if self.volume is None:
            self.volume = np.zeros_like(self.penetration)
        if self.clamped is None:
            self.clamped = np.zeros(len(self.penetration), bool)


def no_contact(n: int) -> ContactPatch:
    """A patch of N wheels clear of the road."""
    z = np.zeros(n)
    return ContactPatch(point=np.zeros((n, 3)), normal=np.tile([0.0, 0.0, 1.0], (n, 1)),
                        penetration=z.copy(), in_contact=np.zeros(n, bool), mu=z.copy(),
                        on_road=np.zeros(n, bool), effective_height=np.full(n, np.nan),
                        forward_slope=z.copy(), camber_slope=z.copy())


class ContactMethod:
    """Base of the contact methods: `evaluate` runs the compiled kernels when numba is on
    (`tireroad.jit.ENABLED`) and the method can use them, else the numpy code they are
    tested against. Compiled, it is one call with the road's queries inside where the road
    has a record (`tireroad.contact.fused`), else the staged kernels with Python road
    queries between them. Subclasses provide ``_evaluate_compiled`` and ``_evaluate_numpy``."""

    def compiled(self) -> bool:
        """True if this method's settings have a compiled path."""
        return True

    def fused_record(self):
        """The record of this method's constants for `tireroad.contact.fused.contact_patch`,
        or None (no fused form: the staged kernels run)."""
        return None

    def evaluate(self, road, centers, spin_axes) -> ContactPatch:
        """Contact of N wheels (centres (N, 3) m, spin axes (N, 3) to the left) with ``road``."""
        from tireroad import jit

        if jit.ENABLED and self.compiled():
            from tireroad.contact.fused import fused_evaluate

            arrays = fused_evaluate(self, road, centers, spin_axes)
            if arrays is not None:
                return ContactPatch(*arrays)
            return self._evaluate_compiled(road, centers, spin_axes)
        return self._evaluate_numpy(road, centers, spin_axes)



def guard(patch: ContactPatch, centers: np.ndarray, spin_axes: np.ndarray, radius: float, width: float,
          cap: np.ndarray) -> ContactPatch:
    """The last check of every method's patch, in place: what no contact may report.

    - penetration at most ``cap`` (m): the deepest vertical overlap of the rigid tire
      (a cylinder of UNLOADED_RADIUS and WIDTH about the spin axis) with the road at the
      samples the method took, plus the method's own discretisation allowance (each
      method's doc; +inf: none); never negative;
    - the contact point inside that cylinder: within UNLOADED_RADIUS of the centre in
      the wheel plane, within WIDTH/2 of it along the spin axis (a point under a
      shoulder is up to sqrt(R0² + (WIDTH/2)²) from the centre); a point of a wheel in
      contact outside it is brought onto the cylinder (a wheel clear of the road keeps
      its point on the road plane under it, which is no contact point);
    - the normal finite, unit and pointing up (vertical if it was not).

    Every wheel corrected is marked in ``patch.clamped``. The methods are built to stay
    inside these bounds (tests/test_contact_bounds.py); the guard is a backstop that a
    monitor reports, not a part of any method.
    """
    from tireroad import jit

    if jit.ENABLED:
        from tireroad.contact import kernels as K

        touch = np.array(patch.in_contact, dtype=np.bool_)
        clamped = K.guard_patch(centers, spin_axes, float(radius), float(width), np.asarray(cap, dtype=float),
                                patch.point, patch.normal, patch.penetration, touch)
        patch.in_contact = touch
        patch.clamped = patch.clamped | clamped
        return patch
    cap = np.where(np.isnan(cap), 0.0, np.maximum(cap, 0.0))          # +inf: no cap
    deep = patch.penetration > cap + 1e-12
    offset = patch.point - centers
    lateral = np.einsum("ij,ij->i", offset, spin_axes)
    in_plane = offset - lateral[:, None] * spin_axes
    dist = np.sqrt(np.einsum("ij,ij->i", in_plane, in_plane))
    far = patch.in_contact & ~((dist <= radius * (1.0 + 1e-9)) & (np.abs(lateral) <= 0.5 * width * (1.0 + 1e-9)))
    length = np.sqrt(np.einsum("ij,ij->i", patch.normal, patch.normal))
    bad_n = ~(np.isfinite(length) & (np.abs(length - 1.0) < 1e-9) & (patch.normal[:, 2] > 0))
    fix = deep | far | bad_n
    if fix.any():
        patch.penetration = np.where(deep, cap, patch.penetration)
        patch.in_contact = patch.in_contact & (patch.penetration > 0)
        finite = np.isfinite(dist) & np.isfinite(lateral)
        scale = np.where(dist > radius, radius / np.where(dist > 0, dist, 1.0), 1.0)
        moved = (centers + in_plane * scale[:, None]
                 + np.clip(lateral, -0.5 * width, 0.5 * width)[:, None] * spin_axes)
        patch.point = np.where(far[:, None], np.where(finite[:, None], moved, centers), patch.point)
        good = np.isfinite(length) & (length > 0)
        n = patch.normal / np.where(good, length, 1.0)[:, None]
        n = np.where((good & (n[:, 2] > 0))[:, None], n, [0.0, 0.0, 1.0])
        patch.normal = np.where(bad_n[:, None], n, patch.normal)
        patch.clamped = patch.clamped | fix
    return patch
