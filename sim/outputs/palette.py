"""One colour per quantity, the same in the figures, the Rerun log and the video.

Matplotlib's default cycle ("tab10"), so that a figure drawn with no colour given
agrees too: the plan's reference ZMP is the first colour, the modified ZMP the second.
The 3-D markers' height is shared too (PIN).
"""

from __future__ import annotations

RGB = tuple[int, int, int]

PIN = 0.15  # [m] the ZMP, DCM and CoM markers: a ball this high on a stem from the floor,
# so that a foot does not hide them (the Rerun log's 3-D view and the video)

ZMP_REFERENCE: RGB = (31, 119, 180)  # tab:blue, the plan's ZMP
ZMP_MODIFIED: RGB = (255, 127, 14)  # tab:orange, after the stabilizer (saturated)
ZMP_MEASURED: RGB = (214, 39, 40)  # tab:red, from the F/T sensors
DCM: RGB = (44, 160, 44)  # tab:green, the measured DCM
COM: RGB = (148, 103, 189)  # tab:purple, the measured CoM
PUSH: RGB = (227, 119, 194)  # tab:pink, the push force
UNPUSHED: RGB = (51, 51, 51)  # the reference of the unpushed shadow run (dashed in figures)
FOOTSTEP_MODIFIED: RGB = ZMP_REFERENCE  # the plan's footsteps, after its footstep change
FOOTSTEP_NOMINAL: RGB = (160, 160, 160)  # before it
SUPPORT: RGB = (0, 0, 0)  # the support polygon
AXIS_X: RGB = ZMP_REFERENCE  # the x and y components of a vector quantity
AXIS_Y: RGB = ZMP_MODIFIED
AXIS_Z: RGB = DCM
LEFT: RGB = ZMP_REFERENCE  # the left and right foot
RIGHT: RGB = ZMP_MEASURED


def mpl(rgb: RGB) -> str:
    """As matplotlib's hex string."""
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def unit(rgb: RGB, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """As RGBA in [0, 1] (MuJoCo's scene geoms)."""
    return (rgb[0] / 255, rgb[1] / 255, rgb[2] / 255, alpha)
