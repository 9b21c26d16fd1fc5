"""Draw maps/office.png: the walls of worlds/office.json rasterised at 0.05 m per pixel
(black = occupied), so that worlds/map_office.json is the same office read from a map.

    python tools/make_office_map.py
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from apfcc2d.world import load

ROOT = Path(__file__).resolve().parents[1]
RES = 0.05
ORIGIN = (-13.0, -10.0)
SIZE = (26.0, 20.0)


def main() -> None:
    w = load(ROOT / "worlds" / "office.json")
    wpx, hpx = int(round(SIZE[0] / RES)), int(round(SIZE[1] / RES))
    img = np.full((hpx, wpx), 255, np.uint8)

    def px(p):
        return (int(round((p[0] - ORIGIN[0]) / RES - 0.5)),
                int(round(hpx - 1 - ((p[1] - ORIGIN[1]) / RES - 0.5))))

    for o in w.obstacles:
        if o.shape != "polyline":
            continue
        pts = [px((o.position[0] + x, o.position[1] + y)) for x, y in o.points]
        thick = max(1, int(round(2 * o.radius / RES)))
        for a, b in zip(pts, pts[1:], strict=False):
            cv2.line(img, a, b, 0, thick, cv2.LINE_8)
    out = ROOT / "maps" / "office.png"
    cv2.imwrite(str(out), img)
    print(f"wrote {out} ({wpx} x {hpx} px, {RES} m/px)")


if __name__ == "__main__":
    main()
