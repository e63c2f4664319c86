"""Render ``e2dr.png`` (home pose, front three-quarter view) headless with EGL.

MUJOCO_GL=egl python models/e2dr/render.py
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent


def main() -> None:
    model = mujoco.MjModel.from_xml_path(str(HERE / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = (0.0, 0.0, 0.85)
    cam.distance, cam.azimuth, cam.elevation = 3.2, 150.0, -12.0
    with mujoco.Renderer(model, height=640, width=480) as renderer:
        renderer.update_scene(data, cam)
        pixels = renderer.render()
    import matplotlib.pyplot as plt

    plt.imsave(HERE / "e2dr.png", np.ascontiguousarray(pixels))
    print(f"wrote {HERE / 'e2dr.png'}")


if __name__ == "__main__":
    main()
