"""Measures a screenshot of the Rerun viewer: how much of the window the 3-D view takes, and
how much of it the particles' material colours cover. Prints a JSON summary.

usage: python3 tests/viewer_screenshot.py SCREENSHOT.png R,G,B [R,G,B ...]

The 3-D view is found as the run of 'scene' pixels (its pale background, or a material colour)
along the window's middle row from the left edge, and down its middle column: the panel's
width and height as fractions of the window's. Its background is the viewer's pale green-grey gradient
(hue 0.2-0.55, saturation 0.05-0.35), which no other panel has. A pixel has a material's colour when its hue is
within 0.04 of the material's and it is saturated (> 0.5) and not dark (> 0.25): the viewer
shades its spheres, which changes lightness, not hue.
"""
import colorsys
import json
import sys

from PIL import Image

shot = Image.open(sys.argv[1]).convert("RGB")
materials = [tuple(int(x) for x in a.split(",")) for a in sys.argv[2:]]
width, height = shot.size
px = shot.load()
hsv = lambda c: colorsys.rgb_to_hsv(*(x / 255 for x in c))
targets = [hsv(m) for m in materials]


def material(c):
    h, s, v = hsv(c)
    for k, (th, _, _) in enumerate(targets):
        if min(abs(h - th), 1 - abs(h - th)) < 0.04 and s > 0.5 and v > 0.25:
            return k
    return None


def scene(c):
    h, s, v = hsv(c)
    return material(c) is not None or (0.2 < h < 0.55 and 0.05 < s < 0.35 and v > 0.55)


def run(points, gap=12):
    """Pixels up to the first gap of `gap` pixels that are not scene (a box edge or a contact
    line inside the view is not its end)."""
    last, missed = 0, 0
    for n, p in enumerate(points, 1):
        if scene(px[p]):
            last, missed = n, 0
        else:
            missed += 1
            if missed >= gap:
                break
    return last


# Start inside the view, below its title bar: the view's top-left content corner.
y_mid, x_mid = height // 2, width // 20
view_width = run((x, y_mid) for x in range(width)) / width
top = next((y for y in range(height - 20) if all(scene(px[x_mid, y + k]) for k in range(20))), height)
view_height = run((x_mid, y) for y in range(top, height)) / height
counts = [0] * len(materials)
total = 0
for y in range(0, height, 2):
    for x in range(0, width, 2):
        total += 1
        k = material(px[x, y])
        if k is not None:
            counts[k] += 1
print(json.dumps({
    "size": [width, height],
    "view_width_fraction": view_width,
    "view_height_fraction": view_height,
    "material_fractions": [c / total for c in counts],
}))
