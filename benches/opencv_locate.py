#!/usr/bin/env python3
"""The issue's OpenCV yardstick for `asmplan locate`: the same coarse-to-fine method
written with cv2.matchTemplate (TM_CCOEFF_NORMED) and cv2.warpAffine.

For each template: Gaussian pyramids (cv2.pyrDown) of scene and template; at the
coarsest level where the template is still 12 px across, every scale of 0.85-1.2 and
every angle (steps that move the template's rim by 4 px), keeping the best place of
each rendering and the 4 best of those (so at least the best angle per scale); then at
each finer level a window of +-2 px, the angle +-step and the scale +-step, steps
halved per level. The templates' alpha is warped with them and passed as matchTemplate's mask
(as asmplan uses it); `--no-mask` drops it (faster, and it finds fewer parts).

Usage: opencv_locate.py [--no-mask] SCENE_DIR...   (each made by `make_scene`: scene.png,
templates/*.png, truth.json). Prints per scene the CPU seconds (process time, all
threads) and the parts found within 3 px of the truth.
"""
import glob
import json
import math
import os
import sys
import time

import cv2
import numpy as np

NO_MASK = "--no-mask" in sys.argv
LEVELS = 4
SCALES = (0.85, 1.2)
ARC = 4.0


def value(img):
    return img[:, :, :3].max(axis=2).astype(np.float32) / 255.0


def alpha(img):
    if img.shape[2] < 4 or NO_MASK:
        return np.ones(img.shape[:2], np.float32)
    return (img[:, :, 3] >= 128).astype(np.float32)


def warp(tm, angle, scale):
    t, mask = tm
    h, w = t.shape
    c = ((w - 1) / 2.0, (h - 1) / 2.0)
    m = cv2.getRotationMatrix2D(c, angle, scale)
    cos, sin = abs(m[0, 0]), abs(m[0, 1])
    nw, nh = int(w * cos + h * sin), int(w * sin + h * cos)
    m[0, 2] += (nw - 1) / 2.0 - c[0]
    m[1, 2] += (nh - 1) / 2.0 - c[1]
    size = (max(nw, 3), max(nh, 3))
    wt = cv2.warpAffine(t, m, size, flags=cv2.INTER_LINEAR)
    if NO_MASK:
        return wt, None
    wm = (cv2.warpAffine(mask, m, size, flags=cv2.INTER_LINEAR) >= 0.999).astype(np.float32)
    return wt, wm


def steps(radius):
    n_angles = max(12, math.ceil(2 * math.pi * radius / ARC))
    span = math.log(SCALES[1] / SCALES[0])
    n_scales = max(1, math.ceil(span * radius / ARC) + 1)
    return 360.0 / n_angles, n_angles, span / max(1, n_scales - 1), n_scales


def score_window(scene, tm, cx, cy, reach):
    t, mask = tm
    h, w = t.shape
    x0, y0 = int(round(cx - (w - 1) / 2.0)) - reach, int(round(cy - (h - 1) / 2.0)) - reach
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x0 + w + 2 * reach, scene.shape[1]), min(y0 + h + 2 * reach, scene.shape[0])
    if x1 - x0 < w or y1 - y0 < h:
        return None
    r = np.nan_to_num(cv2.matchTemplate(scene[y0:y1, x0:x1], t, cv2.TM_CCOEFF_NORMED, mask=mask), nan=-1.0)
    _, v, _, loc = cv2.minMaxLoc(r)
    return v, x0 + loc[0] + (w - 1) / 2.0, y0 + loc[1] + (h - 1) / 2.0


def search(scene_pyr, tpl, mask):
    tpl_pyr = [(tpl, mask)]
    for _ in range(LEVELS - 1):
        t, m = tpl_pyr[-1]
        tpl_pyr.append((cv2.pyrDown(t), cv2.pyrDown(m)))
    small = min(tpl.shape) * SCALES[0]
    level = 0
    while level + 1 < LEVELS and small / 2 ** (level + 1) >= 12:
        level += 1
    radius = 0.5 * math.hypot(*tpl.shape) / 2 ** level * math.sqrt(SCALES[0] * SCALES[1])
    da, n_angles, ds, n_scales = steps(radius)
    cands = []
    for k in range(n_scales):
        scale = SCALES[0] * math.exp(ds * k)
        for j in range(n_angles):
            t, m = warp(tpl_pyr[level], j * da, scale)
            r = np.nan_to_num(
                cv2.matchTemplate(scene_pyr[level], t, cv2.TM_CCOEFF_NORMED, mask=m), nan=-1.0
            )
            _, v, _, loc = cv2.minMaxLoc(r)
            h, w = t.shape
            cands.append((v, loc[0] + (w - 1) / 2.0, loc[1] + (h - 1) / 2.0, j * da, scale))
    cands.sort(reverse=True)
    cands = cands[: 4]
    for lv in range(level - 1, -1, -1):
        da, ds = da / 2.0, ds / 2.0
        refined = []
        for v, x, y, a, s in cands:
            best = (-2.0, x * 2, y * 2, a, s)
            for a2, s2 in ((a, s), (a - da, s), (a + da, s), (a, s * math.exp(-ds)), (a, s * math.exp(ds))):
                got = score_window(scene_pyr[lv], warp(tpl_pyr[lv], a2, s2), x * 2, y * 2, 2)
                if got and got[0] > best[0]:
                    best = (got[0], got[1], got[2], a2, s2)
            refined.append(best)
        cands = sorted(refined, reverse=True)
    return cands[0]


def main():
    for d in [a for a in sys.argv[1:] if a != "--no-mask"]:
        scene = value(cv2.imread(os.path.join(d, "scene.png"), cv2.IMREAD_UNCHANGED))
        truth = {t["name"]: t for t in json.load(open(os.path.join(d, "truth.json")))}
        start = time.process_time()
        pyr = [scene]
        for _ in range(LEVELS - 1):
            pyr.append(cv2.pyrDown(pyr[-1]))
        found = 0
        present = 0
        for f in sorted(glob.glob(os.path.join(d, "templates", "*.png"))):
            name = os.path.splitext(os.path.basename(f))[0]
            img = cv2.imread(f, cv2.IMREAD_UNCHANGED)
            v, x, y, _, _ = search(pyr, value(img), alpha(img))
            t = truth[name]
            if t["present"]:
                present += 1
                found += math.hypot(x - t["x"], y - t["y"]) < 3.0
        cpu = time.process_time() - start
        print(f"{d}\t{cpu:.3f}\t{found}/{present}")


if __name__ == "__main__":
    main()
