"""A contact evaluation in one compiled call, the road's queries inside it.

Each method's compiled path (`ContactMethod._evaluate_compiled`) is three compiled stages
with two Python road queries between them (stencil -> query -> frame -> query -> contact).
Here the same stages and the road's query kernel (`tireroad.roads.compiled.road_query`)
run in one kernel, `contact_patch`: the same kernels on the same arrays, so the same answers
to the bit (tests/test_fused_contact.py), without the Python between them.

The method comes in as a record of its constants (`method_record`: a namedtuple whose
class names the method; `contact_patch` picks the method's stages by it at compile time),
the road as its record (`tireroad.roads.compiled.kernel_road`). `fused_patch` is the
Python face: the patch's arrays (`FusedPatch`), or None where the inputs need the checks
of the method's own path (non-finite centres, zero spin axes: its error names the wheel);
`fused_evaluate` is what `ContactMethod.evaluate` calls first. The methods build their
records (``fused_record``); this module imports none of them.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from tireroad import jit
from tireroad.contact import geometry as g
from tireroad.contact import kernels as K
from tireroad.roads.compiled import record_of, road_query

# the stencil of the patch plane (`geometry.stencil_args` and the lattice offset) leads each record
_STENCIL = "dx rx kx dw rw kw offset r0 width passes bridge ridge"
OnePointRecord = namedtuple("OnePointRecord", _STENCIL + " rise cxi czeta cw")
VolumeRecord = namedtuple("VolumeRecord", _STENCIL + " rise xi_lattice spacing w along strips r2 xi_hi strip_width "
                                                     "gauss_t gauss_w table_volume table_pen half_length fit_ridge "
                                                     "allowance")
EnvelopingRecord = namedtuple("EnvelopingRecord", _STENCIL + " rise cams xi_lattice spacing w along lanes r_lane "
                                                             "u_lattice reach a_e b_e c_e l_s lane_width table_volume "
                                                             "table_pen fit_ridge allowance")


def method_record(method):
    """The record of a contact method's constants for `contact_patch` (the method's
    ``fused_record``, made once and kept on the method as ``_record``), or None where its
    settings have no fused form or numba is off."""
    if not jit.ENABLED or not method.compiled():
        return None
    record = getattr(method, "_record", False)
    if record is False:
        record = method._record = method.fused_record()
    return record


def stencil_head(method) -> tuple:
    """The fields every record starts with: the patch plane's stencil and its constants."""
    return (*method._stencil, g.LATTICE_OFFSET, method.radius, method.width, g.PATCH_PASSES, g.BRIDGE_DEPTH,
            g.PATCH_RIDGE)


FusedPatch = namedtuple("FusedPatch", "point normal penetration in_contact mu on_road effective_height "
                                       "forward_slope camber_slope volume clamped")


def fused_evaluate(method, road, centers, spin_axes) -> FusedPatch | None:
    """``method.evaluate(road, ...)`` in one compiled call where the road and the method have
    records (kept on each: `tireroad.roads.compiled.record_of`, ``method._record``), else
    None. The arrays of the `tireroad.contact.base.ContactPatch` it makes."""
    road_record = record_of(road)
    record = None if road_record is None else method_record(method)
    if record is None:
        return None
    return fused_patch(road_record, record, centers, spin_axes)


def fused_patch(road_record, record, centers, spin_axes) -> FusedPatch | None:
    """`contact_patch` of the records: the patch's arrays, or None where the inputs need the
    method's own checks (the caller then evaluates the method, which raises)."""
    c = np.asarray(centers, dtype=float)
    s = np.asarray(spin_axes, dtype=float)
    if not (c.ndim == 2 and c.shape[1] == 3 and s.shape == c.shape):
        return None
    valid, point, normal, pen, touch, mu, height, fwd, cam, on_road, clamped, volume = contact_patch(
        road_record, record, c, s)
    if not valid:
        return None
    return FusedPatch(point, normal, pen, touch, mu, on_road, height, fwd, cam, volume, clamped)


@jit.kernel
def _stencil(m, c, s):
    """Unit spin axes and the patch stencil (`kernels.stencil_stage`); invalid inputs (which
    the caller refuses) are replaced by a level wheel at the origin so that nothing below
    indexes by a NaN."""
    valid, y, px, py, xi, w, tent, hf = K.stencil_stage(c, s, m.dx, m.rx, m.kx, m.dw, m.rw, m.kw, m.offset)
    if not valid:
        c = np.zeros(c.shape)
        s = np.zeros(c.shape)
        s[:, 1] = 1.0
        valid2, y, px, py, xi, w, tent, hf = K.stencil_stage(c, s, m.dx, m.rx, m.kx, m.dw, m.rw, m.kw, m.offset)
    return valid, c, y, px, py, xi, w, tent, hf


def one_point_patch(road, m, c, s):
    """`OnePoint._evaluate_compiled` (one iteration) in one call: (valid, point, normal, pen,
    in_contact, mu, height, forward, camber, on_road, clamped, volume)."""
    valid, c, y, px, py, xi, w, tent, hf = _stencil(m, c, s)
    z, nq, mu, inside = road_query(road, px, py)
    n, mu_p, any_ok, frames, cos, qx, qy, qz = K.one_point_plane(
        c, y, z, nq, mu, inside, hf, xi, w, tent, m.r0, m.width, m.passes, m.bridge, m.rise, m.ridge,
        m.cxi, m.czeta, m.cw)
    z, nq, mu, inside = road_query(road, qx, qy)
    p, nn, pen, touch, mu_o, height, fwd, cam, on_road, clamped = K.one_point_contact(
        c, y, n, frames, cos, qz, z, nq, mu, inside, m.cxi, m.cw, mu_p, any_ok, m.r0, m.width)
    return valid, p, nn, pen, touch, mu_o, height, fwd, cam, on_road, clamped, np.zeros(c.shape[0])


def volume_patch(road, m, c, s):
    """`EquivalentVolume._evaluate_compiled` in one call (returns as `one_point_patch`)."""
    valid, c, y, px, py, xi, w, tent, hf = _stencil(m, c, s)
    z, nq, mu, inside = road_query(road, px, py)
    n0, mu0, ok0, frames, cos0, height0, depth_q, phase, xi_l, qx, qy, qz = K.volume_frame(
        c, y, z, nq, mu, inside, hf, xi, w, tent, m.r0, m.width, m.passes, m.bridge, m.rise, m.ridge,
        m.xi_lattice, m.spacing, m.w)
    z, nq, mu, inside = road_query(road, qx, qy)
    p, nn, pen, touch, mu_o, height, fwd, cam, on_road, clamped, volume = K.volume_stage(
        c, y, qx, qy, qz, z, nq, mu, inside, n0, mu0, ok0, frames, cos0, height0, depth_q, phase, xi_l, m.r0,
        m.width, m.along, m.strips, m.spacing, m.w, m.r2, m.xi_hi, m.strip_width, m.gauss_t, m.gauss_w,
        m.table_volume, m.table_pen, m.half_length, m.fit_ridge, m.allowance)
    return valid, p, nn, pen, touch, mu_o, height, fwd, cam, on_road, clamped, volume


def enveloping_patch(road, m, c, s):
    """`Enveloping._evaluate_compiled` in one call (returns as `one_point_patch`)."""
    valid, c, y, px, py, xi, w, tent, hf = _stencil(m, c, s)
    z, nq, mu, inside = road_query(road, px, py)
    n0, mu0, ok0, frames, cos0, depth_q, phase, xi_l, qx, qy, qz = K.cam_frame(
        c, y, z, nq, mu, inside, hf, xi, w, tent, m.r0, m.width, m.passes, m.bridge, m.rise, m.ridge,
        m.cams, m.xi_lattice, m.spacing, m.w)
    z, nq, mu, inside = road_query(road, qx, qy)
    p, nn, pen, touch, mu_o, height, fwd, cam, on_road, clamped, volume = K.enveloping_stage(
        c, y, qx, qy, qz, z, nq, mu, inside, n0, mu0, ok0, frames, cos0, depth_q, phase, m.r0, m.width,
        m.along, m.lanes, m.cams, m.w, m.r_lane, m.u_lattice, m.reach, m.a_e, m.b_e, m.c_e, m.l_s,
        m.lane_width, m.spacing, m.table_volume, m.table_pen, m.fit_ridge, m.allowance)
    return valid, p, nn, pen, touch, mu_o, height, fwd, cam, on_road, clamped, volume


def _contact_patch(road, m, c, s):
    """The method's fused evaluation by its record's class (``contact_patch`` compiled)."""
    raise TypeError("contact_patch is compiled only")


if jit.ENABLED:
    from numba.extending import overload

    _STAGES = {OnePointRecord: jit.kernel(one_point_patch), VolumeRecord: jit.kernel(volume_patch),
               EnvelopingRecord: jit.kernel(enveloping_patch)}
    one_point_patch, volume_patch, enveloping_patch = (_STAGES[r] for r in (OnePointRecord, VolumeRecord,
                                                                             EnvelopingRecord))

    @overload(_contact_patch, jit_options={"nogil": True, "error_model": "numpy"})
    def _contact_patch_overload(road, m, c, s):
        stage = _STAGES.get(getattr(m, "instance_class", None))
        if stage is None:
            return None

        def impl(road, m, c, s):
            return stage(road, m, c, s)
        return impl

    @jit.kernel
    def contact_patch(road, m, c, s):
        """The contact of wheels at centres ``c`` (N, 3) m with spin axes ``s`` (N, 3) on the
        road record ``road`` by the method record ``m`` (module doc): (valid, point, normal,
        pen, in_contact, mu, height, forward, camber, on_road, clamped, volume)."""
        return _contact_patch(road, m, c, s)
else:
    contact_patch = _contact_patch
