"""Does the given mount (and depth scale) agree with the floor the camera sees?

A wrong unit or sign gives a scan that looks plausible and is wrong: a TUM frame read
without ``--depth-scale 5000`` puts everything 5x too far; ``--tilt 0.48`` (radians by
mistake) turns the floor into a wall of obstacles; ``--tilt -27.5`` looks up instead of down;
``--height 1740`` is millimetres. depthnav can see the floor, so it checks: it fits the floor
with no prior beyond "somewhere below the camera" and compares. The result is a list of
:class:`MountDiagnostic` (empty when all agree), each one line with the likely cause and
the fix. Nothing here refuses an odd mount: callers warn, they do not fail.

Frames and signs as everywhere in depthnav (tilt > 0 looks down, roll > 0 dips the image's
right side); heights in metres, angles in radians in the API, degrees in the messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from depthnav.core.errors import CalibrationError
from depthnav.geometry.camera import CameraModel
from depthnav.geometry.mount import SensorMount
from depthnav.geometry.rays import floor_rays
from depthnav.io.depth_image import depth_to_metres
from depthnav.perception.floor_calibration import FloorCalibration, FloorPrior, calibrate_floor

__all__ = ["MountDiagnostic", "check_mount", "check_mount_values", "likely_depth_scale"]

#: the floor estimate must differ by more than this from the given mount to be reported
HEIGHT_TOLERANCE_REL = 0.25
TILT_TOLERANCE_RAD = math.radians(6.0)
ROLL_TOLERANCE_RAD = math.radians(6.0)

#: the wide prior of the check: anywhere from 5 cm to 30 m above the floor, any downward look
_WIDE_PRIOR = FloorPrior(0.05, 30.0, math.radians(-45.0), math.radians(89.0),
                         math.radians(-30.0), math.radians(30.0))


@dataclass(frozen=True)
class MountDiagnostic:
    """One disagreement: ``code`` (stable, for programs) and a one-line ``message``.

    Codes: ``height_units``, ``depth_scale``, ``tilt_radians``, ``tilt_sign``,
    ``height_mismatch``, ``tilt_mismatch``, ``roll_mismatch``, ``floor_as_obstacles``,
    ``no_floor``.
    """

    code: str
    message: str

    def __str__(self) -> str:
        return self.message


def check_mount_values(mount: SensorMount) -> list[MountDiagnostic]:
    """Checks of the numbers alone (no image): a height that is surely not in metres."""
    h = mount.height_m
    out: list[MountDiagnostic] = []
    if h > 10.0:
        for factor, unit in ((1000.0, "millimetres"), (100.0, "centimetres")):
            if 0.05 <= h / factor <= 5.0:
                out.append(MountDiagnostic(
                    "height_units", f"height {h:g} m looks like {unit}: is --height "
                    f"{h / factor:g} (metres) meant?"))
                break
    return out


#: the check's floor fits run on the plain-NumPy kernels: a one-off diagnostic must not load
#: numba (~0.5 s, the start-up of a one-frame `depthnav scan`), and its verdict must not depend
#: on what else the process has loaded
_KERNELS = "numpy"

#: depth-scale mistakes users make: TUM's 5000 read as millimetres, metres as millimetres...
_SCALE_FACTORS = (5.0, 0.2, 1000.0, 0.001, 10.0, 0.1, 2.0, 0.5)


def _fit(z_m: np.ndarray, camera: CameraModel) -> FloorCalibration | None:
    """The floor fit with the wide prior, or None when there is no floor plane."""
    try:
        fit = calibrate_floor(z_m, camera, _WIDE_PRIOR, kernels=_KERNELS)
    except CalibrationError:  # e.g. a wall facing the camera fits as a 90 deg "floor"
        return None
    return fit if fit.has_estimate else None


def check_mount(depth: np.ndarray, camera: CameraModel, mount: SensorMount, *,
                depth_scale: float | None = None, encoding: str | None = None,
                ground_margin_m: float = 0.05, range_max_m: float = 8.0,
                ) -> list[MountDiagnostic]:
    """Compare ``mount`` and ``depth_scale`` with the floor seen in one depth frame.

    ``depth`` is 16UC1 (``depth_scale`` units per metre, default 1000) or 32FC1 (metres).
    Returns the diagnostics, most specific first; empty when the frame agrees (or shows too
    little floor to tell and nothing looks wrong).

    Parameters
    ----------
    depth : ndarray, shape (H, W)
        One depth frame.
    camera : CameraModel
        Its intrinsics.
    mount : SensorMount
        The mount to check.
    depth_scale : float
        Raw units per metre of a 16UC1 frame.
    encoding : str, optional
        ``16UC1`` / ``32FC1`` (inferred from the dtype when None).
    ground_margin_m, range_max_m : float
        The scan settings the check applies (m).
    """
    out = check_mount_values(mount)
    scale = 1000.0 if depth_scale is None else float(depth_scale)
    z = depth_to_metres(np.asarray(depth), encoding, depth_scale)
    given_tilt, given_roll, given_h = mount.tilt_rad, mount.roll_rad, mount.height_m
    fit = _fit(z, camera)
    height_ok = fit is not None and abs(fit.height_m / given_h - 1.0) <= HEIGHT_TOLERANCE_REL
    if not height_ok and not any(d.code == "height_units" for d in out):
        # a wrong depth scale scales the whole scene: at the right one the floor fits
        for f in _SCALE_FACTORS:
            alt = _fit((z / np.float32(f)).astype(np.float32), camera)
            if alt is not None and abs(alt.height_m / given_h - 1.0) <= 0.15 \
                    and abs(alt.tilt_rad - given_tilt) <= TILT_TOLERANCE_RAD:
                word = "far" if f > 1 else "near"
                if np.asarray(depth).dtype == np.uint16:
                    fix = (f"is --depth-scale {scale * f:g} right? (now {scale:g} units per "
                           "metre)")
                else:
                    fix = "are the float depths in metres?"
                out.append(MountDiagnostic(
                    "depth_scale", f"depths look {max(f, 1 / f):g}x too {word}: divided by {f:g} "
                    f"the floor fits the mount ({alt.height_m:.2f} m, {alt.mount.tilt_deg:.1f} "
                    f"deg); {fix}"))
                return out
    if fit is not None:
        est = fit.mount
        if not height_ok and not any(d.code == "height_units" for d in out):
            out.append(MountDiagnostic(
                "height_mismatch", f"the floor in this frame is {est.height_m:.2f} m below "
                f"the camera, the mount says {given_h:g} m: check --height (or run "
                "depthnav calibrate)"))
        if abs(est.tilt_rad - given_tilt) > TILT_TOLERANCE_RAD:
            est_deg, given_deg = est.tilt_deg, math.degrees(given_tilt)
            if 0.0 < abs(given_deg) < 1.6 and abs(math.degrees(given_deg) - est_deg) < 4.0:
                out.append(MountDiagnostic(
                    "tilt_radians", f"tilt {given_deg:g} looks like radians: the floor says "
                    f"{est_deg:.1f} deg (= {math.radians(est_deg):.2f} rad); tilts are degrees "
                    "on the command line and in YAML"))
            elif abs(est_deg + given_deg) < 4.0 and abs(given_deg) > 2.0:
                out.append(MountDiagnostic(
                    "tilt_sign", f"tilt {given_deg:g} deg has the wrong sign: the floor says "
                    f"{est_deg:.1f} deg (tilt > 0 looks down toward the floor)"))
            else:
                out.append(MountDiagnostic(
                    "tilt_mismatch", f"the floor in this frame says tilt {est_deg:.1f} deg, the "
                    f"mount says {given_deg:g} deg: check --tilt (or run depthnav calibrate)"))
        if abs(est.roll_rad - given_roll) > ROLL_TOLERANCE_RAD:
            out.append(MountDiagnostic(
                "roll_mismatch", f"the floor in this frame says roll {est.roll_deg:.1f} deg, the "
                f"mount says {math.degrees(given_roll):g} deg"))
        return out
    # no floor plane found: does the given mount turn expected floor into obstacles?
    if z.shape != camera.shape:
        return out
    rz = floor_rays(camera, mount)[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        z_floor = np.where(rz < 0, given_h / -rz, np.inf)
    expect = z_floor < range_max_m
    n_expect = int(expect.sum())
    if n_expect < 0.05 * z.size:
        return out
    valid = expect & np.isfinite(z) & (z > 0)
    if valid.sum() < 0.02 * n_expect:
        out.append(MountDiagnostic(
            "no_floor", f"no depth reading where the mount ({given_h:g} m, "
            f"{math.degrees(given_tilt):g} deg) puts the floor within {range_max_m:g} m: check "
            "the mount, the depth scale and the encoding"))
        return out
    with np.errstate(invalid="ignore"):
        height = given_h + z * rz
    obstacle = valid & (height > ground_margin_m)
    share = float(obstacle.sum()) / float(valid.sum())
    if share > 0.8:
        out.append(MountDiagnostic(
            "floor_as_obstacles", f"{100 * share:.0f} % of the pixels where the mount "
            f"({given_h:g} m, {math.degrees(given_tilt):g} deg) puts the floor are obstacles: "
            "check --height, --tilt (degrees, > 0 looks down) and --depth-scale"))
    return out


def likely_depth_scale(depth: np.ndarray, camera: CameraModel, prior: FloorPrior,
                       depth_scale: float | None = None) -> tuple[float, SensorMount] | None:
    """A depth scale under which the frame's floor fits ``prior`` when the given one fails.

    For a 16UC1 ``depth`` read with ``depth_scale`` units per metre (default 1000) whose
    floor does not fit the prior, try the scales users confuse (5000 of TUM, metres as
    millimetres ...). Returns ``(units_per_metre, mount)`` of the first that fits, or None.

    Parameters
    ----------
    depth : ndarray, shape (H, W)
        One 16UC1 depth frame.
    camera : CameraModel
        Its intrinsics.
    prior : FloorPrior
        The mounts the floor must fit.
    depth_scale : float
        The scale the frame was read with, units per metre.
    """
    if np.asarray(depth).dtype != np.uint16:
        return None
    scale = 1000.0 if depth_scale is None else float(depth_scale)
    z = depth_to_metres(np.asarray(depth), None, scale)
    for f in _SCALE_FACTORS:
        try:
            fit = calibrate_floor((z / np.float32(f)).astype(np.float32), camera, prior,
                                  kernels=_KERNELS)
        except CalibrationError:
            continue
        if fit.ok:
            return scale * f, fit.mount
    return None
