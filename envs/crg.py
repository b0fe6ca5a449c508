"""OpenCRG road surfaces (``.crg``) as the studies' roads: the centre line or two wheel tracks.

An OpenCRG file describes a road surface on a curved regular grid: heights z(u, v) [m] on
cross sections along a reference line (u, the distance along it [m]) and long sections across
it (v, the lateral distance, positive to the *left* of the reference line, so x forward, y
left, z up as in this project's models). :func:`load_crg` turns such a surface into a
:class:`~qcar.envs.roads.RoadProfile` (the centre line v = 0, for the quarter car) or a
:class:`~qcar.envs.two_track.TwoTrackRoad` (the wheel tracks at v = +b/2, the left, and
v = -b/2, the right, for the full car of track width b).

The file is read and evaluated by pycrg, Python bindings of the ASAM OpenCRG C library (the
optional extra ``crg``): it reads every data format of the standard (text LRFI, LDFI and binary
KRBI, KDBI), long sections at fixed or at explicit v positions, the reference line's heading,
slope and banking and the file's modifiers and options, and evaluates the surface as the
OpenCRG tools do (linear interpolation between the grid nodes). The heights are the surface's
elevation ``uv_to_z``: the grid plus the reference line's elevation (its slope integrated)
and its banking times v. A constant grade or crossfall changes nothing in a ride run (each
wheel starts in equilibrium on its own start height); their changes along the road reach
the car as the slow heave, pitch and roll they are.

A curved reference line is taken as the path the car follows: its centre drives along u at
the run's speed and its axles stay square to the reference line, so the tracks at v = +-b/2
are the heights under the wheels at each u (the outer wheels' longer path is in the grid
itself). The curve's lateral acceleration and the body roll it causes are not modelled.

What pycrg's loader lets through and this reader refuses, each with the file named:

* a file without ``$ROAD_CRG`` or without its ``REFERENCE_LINE_INCREMENT``, which the
  specification makes mandatory; the C library would take 0.01 m and stretch or squeeze the
  road without a word;
* long sections given by number (``D:long section 3,m``) without ``LONG_SECTION_V_RIGHT``,
  ``LONG_SECTION_V_LEFT`` and ``LONG_SECTION_V_INCREMENT``, which the specification requires
  to place them (the C library places such a road from v = 0 to its width, left of the
  reference line, where the OpenCRG samples mean it centred);
* a ``REFERENCE_LINE_END_U`` or v borders that disagree with the data read (a truncated
  file, or a header for another grid);
* NaN heights (OpenCRG's "no data") under a wheel track: OpenCRG would fill them from the
  nearest data across the road (its default ``GRID_NAN_MODE``), which is no measured height;
* a track outside the road's lateral range (the surface would be extrapolated), and a
  reference line so tight that its centre of curvature lies inside a track;
* a file that refers to another one (``$ROAD_CRG_FILE``): give the referenced file.

References
----------
ASAM OpenCRG 1.2 specification, chapter "OpenCRG data format": "Curved regular grids" (the
u/v/z co-ordinates), "OpenCRG data files" (the sections and which are mandatory), "Road
parameters" (``$ROAD_CRG``: ``REFERENCE_LINE_INCREMENT`` mandatory, the v borders and
increment), "Data definition" (``$KD_DEFINITION``: ``D:long section X,m`` needs the width
and the v increment; ``D:long section at v = X,m``; v negative right of the reference line),
"Modifiers" (``GRID_NAN_MODE``).
"""

from __future__ import annotations

import logging
import math
import re
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from qcar.parameter_files import finite_positive

from .roads import MAX_ROAD_SAMPLES, RoadProfile
from .two_track import TwoTrackRoad

__all__ = ["CRG_EXTRA", "load_crg"]

CRG_EXTRA = "crg"
"""The optional extra that installs pycrg (``pip install 'qcar-ride[crg]'``)."""

_NUMBERED = re.compile(r"long section\s+\d+\s*$", re.IGNORECASE)  # D:long section 3,m
_AT_V = re.compile(r"long section at v\s*=", re.IGNORECASE)  # D:long section at v = -1.25,m
_V_ENTRIES = ("long_section_v_right", "long_section_v_left", "long_section_v_increment")


def _pycrg(path: Path):
    try:
        import pycrg
    except ImportError:
        raise ValueError(f"{path}: reading an OpenCRG file needs pycrg, the [{CRG_EXTRA}] extra: "
                         f"pip install 'qcar-ride[{CRG_EXTRA}]' (or pip install pycrg)") from None
    return pycrg


@contextmanager
def _quiet():
    """Keep OpenCRG's messages (logged to the ``pycrg`` logger) off the terminal while a file
    is read: what matters for the heights is checked here and raised as one error; the rest
    (the x/y reconstruction of the reference line, notices) does not touch the heights."""
    logger = logging.getLogger("pycrg")

    def drop(record) -> bool:
        return False

    logger.addFilter(drop)
    try:
        yield
    finally:
        logger.removeFilter(drop)


def _reasons(exc) -> str:
    """The OpenCRG reasons a pycrg error carries, without the library's generic last line."""
    texts = [text.strip() for level, text in getattr(exc, "messages", ()) if level <= 2]
    texts = [t for t in texts if t and "error loading" not in t and "released data set" not in t]
    return "; ".join(texts) or str(exc)


def _number(header, key: str) -> float | None:
    value = header.road.get(key)
    return value if isinstance(value, float) and math.isfinite(value) else None


def _check_header(path: Path, header) -> None:
    """The mandatory entries the C loader would silently default (see the module's notes)."""
    if header.file_reference is not None:
        raise ValueError(f"{path}: refers to another OpenCRG file ($ROAD_CRG_FILE {header.file_reference}); "
                         "give that file itself")
    if not header.road and not header.channels:
        raise ValueError(f"{path}: not an OpenCRG file (it has neither of the blocks OpenCRG requires, $ROAD_CRG and "
                         "$KD_DEFINITION)")
    if not header.road:
        raise ValueError(f"{path}: no $ROAD_CRG block (the road parameters, mandatory in OpenCRG: at least "
                         "REFERENCE_LINE_INCREMENT, the spacing of the cross sections)")
    if "reference_line_increment" not in header.road:
        raise ValueError(f"{path}: $ROAD_CRG has no REFERENCE_LINE_INCREMENT (the spacing of the cross sections "
                         "along the reference line [m], mandatory in OpenCRG)")
    increment = _number(header, "reference_line_increment")
    if increment is None or increment <= 0.0:
        raise ValueError(f"{path}: REFERENCE_LINE_INCREMENT = {header.road['reference_line_increment']!r} must be "
                         "a number > 0 [m]")
    sections = [c for c in header.channels if c.kind == "D" and c.name.lower().startswith("long section")]
    if not header.channels:
        raise ValueError(f"{path}: no $KD_DEFINITION block (the data definition, mandatory in OpenCRG: its D: "
                         "lines name the data's columns)")
    if not sections:
        raise ValueError(f"{path}: $KD_DEFINITION defines no long section (D:long section ...,m): the file holds "
                         "no road heights")
    numbered = [c for c in sections if _NUMBERED.match(c.name)]
    if numbered:
        missing = [k.upper() for k in _V_ENTRIES if _number(header, k) is None]
        if missing:
            raise ValueError(f"{path}: its long sections are numbered (D:{numbered[0].name},m ...) but $ROAD_CRG "
                             f"lacks {', '.join(missing)}: OpenCRG needs the road's borders and the v increment to "
                             "place numbered long sections across the road")
        right, left, step = (_number(header, k) for k in _V_ENTRIES)
        count = (left - right) / step + 1.0 if step > 0.0 else float("nan")
        if not (left > right and abs(count - len(numbered)) < 1e-6 * len(numbered)):
            raise ValueError(f"{path}: LONG_SECTION_V_RIGHT = {right:g} m to LONG_SECTION_V_LEFT = {left:g} m every "
                             f"LONG_SECTION_V_INCREMENT = {step:g} m does not give its {len(numbered)} numbered long "
                             "sections")
    elif any(not _AT_V.match(c.name) for c in sections):
        odd = next(c for c in sections if not _AT_V.match(c.name))
        raise ValueError(f"{path}: long section 'D:{odd.name}' is neither numbered (D:long section 3,m) nor "
                         "placed (D:long section at v = -1.25,m)")


def _check_grid(path: Path, header, dataset) -> None:
    """The data as read against what the header declares (before any modifier moves it)."""
    (u0, u1), (v_right, v_left) = dataset.u_range(), dataset.v_range()
    du = dataset.increments()[0]
    end = _number(header, "reference_line_end_u")
    if end is not None and abs(u1 - end) > 1e-3 * du + 1e-9 * abs(end):
        count = int(round((u1 - u0) / du)) + 1
        raise ValueError(f"{path}: REFERENCE_LINE_END_U = {end:g} m, but its {count} cross sections {du:g} m apart "
                         f"from u = {u0:g} m end at u = {u1:g} m (a truncated file, or a header of another grid)")
    for key, value in (("long_section_v_right", v_right), ("long_section_v_left", v_left)):
        declared = _number(header, key)
        if declared is not None and abs(value - declared) > 1e-6 * max(1.0, abs(declared)):
            raise ValueError(f"{path}: {key.upper()} = {declared:g} m, but its long sections lie at v = "
                             f"{v_right:g} ... {v_left:g} m")


def load_crg(path: str | Path, *, track_width: float | None = None,
             dx: float | None = None) -> RoadProfile | TwoTrackRoad:
    """Read an OpenCRG road surface as one track or two wheel tracks, on an even grid.

    Parameters
    ----------
    path : str or Path
        The ``.crg`` file, in any OpenCRG data format.
    track_width : float, optional
        Distance between the left and right wheel paths [m]. Without it the centre line
        (v = 0) is returned as one :class:`~qcar.envs.roads.RoadProfile`; with it the tracks
        at v = +track_width/2 (left: OpenCRG's v is positive to the left) and
        v = -track_width/2 (right) as a :class:`~qcar.envs.two_track.TwoTrackRoad`.
    dx : float, optional
        Sample spacing along the road [m]; by default the file's reference line increment
        (the grid's own cross sections). Heights between cross sections are interpolated
        linearly, as OpenCRG evaluates its surface.

    Returns
    -------
    RoadProfile or TwoTrackRoad
        Distances from the start of the data (u - u_start) [m] on the grid of ``dx``, up to
        the last cross section; heights z(u, v) [m] as OpenCRG evaluates them after the
        file's modifiers (grid, reference line elevation and banking).

    Raises
    ------
    ValueError
        Naming the file and what is wrong: pycrg missing (the ``crg`` extra), a file that is
        not OpenCRG, a missing mandatory block or entry, a header that disagrees with the
        data, no data (NaN) under a track, a track outside the road's width, a reference
        line whose centre of curvature lies inside a track.
    """
    path = Path(path)
    if track_width is not None:
        track_width = finite_positive("track_width", track_width, "m")
    if dx is not None:
        dx = finite_positive("dx", dx, "m")
    pycrg = _pycrg(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such OpenCRG file" if not path.exists() else f"{path}: not a file")
    try:
        header = pycrg.read_header(path)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the OpenCRG file ({exc.strerror or exc})") from None
    _check_header(path, header)
    with _quiet():
        try:
            # the data as stored: its NaN must stay visible (OpenCRG's default modifiers fill them)
            dataset = pycrg.DataSet.open(path, apply_modifiers=False)
        except OSError as exc:
            raise ValueError(f"{path}: cannot read the OpenCRG file ({exc.strerror or exc})") from None
        except pycrg.OpenCRGError as exc:
            raise ValueError(f"{path}: not a readable OpenCRG file ({_reasons(exc)})") from None
        with dataset:
            _check_grid(path, header, dataset)
            # the file's modifiers (or OpenCRG's defaults), but NaN kept: no invented heights
            dataset.modifier_set_int(pycrg.MOD_GRID_NAN_MODE, pycrg.GRID_NAN_KEEP)
            try:
                dataset.modifiers_apply()
            except pycrg.OpenCRGError as exc:
                raise ValueError(f"{path}: its modifiers ($ROAD_CRG_MODS) are invalid ({_reasons(exc)})") from None
            return _tracks(path, dataset, pycrg, track_width, dx)


def _tracks(path: Path, dataset, pycrg, track_width: float | None, dx: float | None):
    (u0, u1), (v_right, v_left) = dataset.u_range(), dataset.v_range()
    spacing = dataset.increments()[0] if dx is None else dx
    length = u1 - u0
    if (length / spacing) > MAX_ROAD_SAMPLES:
        raise ValueError(f"{path}: dx = {spacing:g} m would sample its {length:g} m into more than "
                         f"{MAX_ROAD_SAMPLES:.0e} points")
    count = int(math.floor(length / spacing + 1e-9)) + 1
    if count < 2:
        raise ValueError(f"{path}: covers {length:g} m, less than two samples {spacing:g} m apart")
    # the last sample may pass u1 by round-off; outside the data OpenCRG gives nothing (below)
    u = np.minimum(u0 + spacing * np.arange(count), u1)
    if track_width is None:
        tracks = [("centre line", 0.0)]
    else:
        tracks = [("left track", 0.5 * track_width), ("right track", -0.5 * track_width)]
    for which, v in tracks:
        if not v_right - 1e-9 <= v <= v_left + 1e-9:
            width = "" if track_width is None else f" (half the track width of {track_width:g} m)"
            raise ValueError(f"{path}: the {which} at v = {v:+g} m{width} lies outside the road's data, v = "
                             f"{v_right:g} ... {v_left:g} m (negative: right of the reference line)")
    contact = dataset.create_contact_point()
    try:
        # nothing beyond the data: a point there is NaN and refused below, not extrapolated
        contact.option_set_int(pycrg.CP_OPTION_BORDER_MODE_U, pycrg.BORDER_MODE_NONE)
        contact.option_set_int(pycrg.CP_OPTION_BORDER_MODE_V, pycrg.BORDER_MODE_NONE)
        curvature = contact.uv_to_pk_many(u, np.zeros_like(u))[1]
        heights = []
        for which, v in tracks:
            v = min(max(v, v_right), v_left)
            z = contact.uv_to_z_many(u, np.full_like(u, v))
            bad = np.flatnonzero(~np.isfinite(z))
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"{path}: no data (NaN) under the {which} at v = {v:+g} m from u = {u[i]:g} m "
                                 f"({bad.size} of its {u.size} samples): OpenCRG would fill them from the nearest "
                                 "data across the road, which is no measured height")
            # the wheel path parallel to a curved reference line folds where 1 - kappa v <= 0
            folds = np.flatnonzero(np.isfinite(curvature) & (1.0 - curvature * v <= 0.0))
            if folds.size:
                i = int(folds[0])
                raise ValueError(f"{path}: the reference line turns with a radius of {1.0 / abs(curvature[i]):.3g} m "
                                 f"at u = {u[i]:g} m, inside the {which} at v = {v:+g} m: that wheel path would "
                                 "fold over itself")
            heights.append(z)
    finally:
        contact.close()
    distance = u - u0
    if track_width is None:
        return RoadProfile(distance=distance, height=heights[0], name=f"{path.name} centre line")
    half = 0.5 * track_width
    left = RoadProfile(distance=distance, height=heights[0], name=f"{path.name} left (v = {half:+g} m)")
    right = RoadProfile(distance=distance, height=heights[1], name=f"{path.name} right (v = {-half:+g} m)")
    return TwoTrackRoad(left, right, name=f"{path.name}, wheel tracks at v = +/-{half:g} m")
