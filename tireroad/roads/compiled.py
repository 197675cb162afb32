"""Roads as a compiled kernel sees them: one record of arrays per road type and `road_query`.

A contact evaluation queries the road twice per step (`tireroad.contact.geometry`); through
``road.query`` each query is a Python call with its argument checks and result object,
about 10-15 µs on 4 wheels. Compiled callers (`tireroad.contact.fused`) instead take the
road as a record (`kernel_road`) and call `road_query` inside their own loop: the same
kernel as the road's ``query`` (`grid.bilinear_query_kernel`, `mesh.grid_query_kernel`,
`crg_kernel.crg_query_kernel`, `rdf2d.road_query_kernel`, `spline.nearest_sample_kernel` with
`spline.spline_query_kernel`, `drum.drum_view_kernel` for the curved view of a test drum), with
the same arguments, so the answers are the same bits.

Each record is a namedtuple whose class names the road type: numba types a namedtuple by
its class and fields, `road_query` picks the kernel from the class at compile time, and
every compiled caller has one specialization per road type, cached on disk like the
other kernels (`tireroad.jit`).

Roads without a record (`kernel_road` returns None) keep the Python path: grids with
spline interpolation, meshes on the embree backend, OpenCRG roads evaluated
by pycrg, 2D profiles without a compiled form, any road type of a user's own. The records
hold the road's arrays, not copies: the OpenCRG search history they carry is the road's
own (a record made for a run follows the road's state through it). `record_of` keeps a
road's record on the road; a road given new arrays after that needs ``road._kernel_record
= None``.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from tireroad import jit

GridRecord = namedtuple("GridRecord", "x0 y0 dx dy nx ny zflat muflat mu_value")
MeshRecord = namedtuple("MeshRecord", "origin h shape cell_start cell_faces coef face_normal walk_mu")
CrgRecord = namedtuple("CrgRecord", "hu hv z vgrid line par flags hist_x hist_y hist_index hist_state vbin")
Road2DRecord = namedtuple("Road2DRecord", "c s offset mu_road kind params")
SplineRecord = namedtuple("SplineRecord", "buckets reach query")     # `SplineRoad`'s tuples, as it passes them
DrumRecord = namedtuple("DrumRecord", "top constants")      # a `DrumView`: its top, `DrumRoad.kernel_constants`


def kernel_road(road):
    """The record of ``road`` for compiled callers (module doc), or None where it has none
    (or numba is off)."""
    if not jit.ENABLED:
        return None
    from tireroad.roads.crg import DIFF_STEP, CrgRoad
    from tireroad.roads.drum import DrumView
    from tireroad.roads.grid import GridRoad
    from tireroad.roads.mesh import GridBackend, MeshRoad
    from tireroad.roads.rdf2d import Road2D
    from tireroad.roads.spline import SplineRoad

    if isinstance(road, GridRoad) and road._spline is None:
        mu_grid = road._muflat if road._muflat is not None else road._zflat[:0]
        return GridRecord(float(road.x0), float(road.y0), float(road.dx), float(road.dy), int(road.nx),
                          int(road.ny), road._zflat, np.asarray(mu_grid, dtype=float),
                          float(np.ravel(road.mu_grid)[0]))
    if isinstance(road, MeshRoad) and isinstance(road.backend, GridBackend):
        b = road.backend
        return MeshRecord(b.origin, b.h, b.shape, b.cell_start, b.cell_faces, road.table.coef, road.face_normal,
                          road.walk_mu)
    if isinstance(road, CrgRoad) and road.evaluator == "kernel":
        t = road.tables
        return CrgRecord(DIFF_STEP * road.increments[0], DIFF_STEP * road.increments[1], t.z, t.v, t.line, t.par,
                         t.flags, t.hist_x, t.hist_y, t.hist_index, t.hist_state, t.vbin)
    if isinstance(road, Road2D):
        compiled = road.profile.kernel_params()
        if compiled is None:
            return None
        kind, params = compiled
        c, s = math.cos(road.rotation), math.sin(road.rotation)     # as Road2D.query
        return Road2DRecord(float(c), float(s), float(road.offset), float(road.mu_road), int(kind),
                            np.ascontiguousarray(params, dtype=float))
    if isinstance(road, SplineRoad):
        return SplineRecord(road._buckets, float(road._reach), road._kernel_data())
    if isinstance(road, DrumView):
        return DrumRecord(float(road.top), road.drum.kernel_constants())
    return None


_NONE = object()


def record_of(road):
    """`kernel_road` of ``road``, made once and kept on the road (``_kernel_record``)."""
    rec = getattr(road, "_kernel_record", None)
    if rec is None:
        rec = kernel_road(road)
        try:
            road._kernel_record = _NONE if rec is None else rec
        except AttributeError:           # a road that takes no attributes: made each time
            pass
        return rec
    return None if rec is _NONE else rec


def road_query(road, x, y):
    """``road.query(x, y)`` of a record (`kernel_road`) as arrays ``z, normal, mu, inside``,
    callable only from compiled code (numba picks the kernel by the record's class)."""
    raise TypeError("road_query is for compiled callers; call road.query(x, y)")


if jit.ENABLED:
    from numba.extending import overload

    @overload(road_query, jit_options={"nogil": True, "error_model": "numpy"})
    def _road_query(road, x, y):
        from tireroad.roads.crg_kernel import crg_query_kernel
        from tireroad.roads.drum import drum_view_kernel
        from tireroad.roads.grid import bilinear_query_kernel
        from tireroad.roads.mesh import grid_query_kernel
        from tireroad.roads.rdf2d import road_query_kernel
        from tireroad.roads.spline import nearest_sample_kernel, spline_query_kernel

        kind = getattr(road, "instance_class", None)
        if kind is GridRecord:
            def grid(road, x, y):
                return bilinear_query_kernel(x, y, road.x0, road.y0, road.dx, road.dy, road.nx, road.ny,
                                             road.zflat, road.muflat, road.mu_value)
            return grid
        if kind is MeshRecord:
            def mesh(road, x, y):
                return grid_query_kernel(x, y, road.origin, road.h, road.shape, road.cell_start, road.cell_faces,
                                         road.coef, road.face_normal, road.walk_mu)
            return mesh
        if kind is CrgRecord:
            def crg(road, x, y):
                return crg_query_kernel(x, y, road.hu, road.hv, road.z, road.vgrid, road.line, road.par,
                                        road.flags, road.hist_x, road.hist_y, road.hist_index, road.hist_state,
                                        road.vbin)
            return crg
        if kind is Road2DRecord:
            def road2d(road, x, y):
                return road_query_kernel(road.kind, road.params, x, y, road.c, road.s, road.offset, road.mu_road)
            return road2d
        if kind is SplineRecord:
            def spline(road, x, y):
                xs, ys, nearest, near = nearest_sample_kernel(x, y, *road.buckets, road.reach)
                return spline_query_kernel(xs, ys, nearest, near, *road.query)
            return spline
        if kind is DrumRecord:
            def drum(road, x, y):
                return drum_view_kernel(x, y, road.top, *road.constants)
            return drum
        return None
