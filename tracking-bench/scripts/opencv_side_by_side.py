"""OpenCV's KCF and MIL beside this project's on the same frames, scored the same way.

Usage: python opencv_side_by_side.py SEQ_DIR [SEQ_DIR ...]
Each SEQ_DIR holds frame_*.png, gt.json ({"bboxes_xywh": one [x, y, w, h] per frame}) and the boxes our
trackers wrote (boxes_kcf.json, boxes_mil.json, from `tracking-bench track`). Both sides
start from the same integer box (gt[0] rounded) and are scored over the frames after the
first: IoU with the truth (0 once lost), centre error in pixels (a lost frame counts with
the last box reported).
"""

import glob
import json
import os
import sys

import cv2


def iou(a, b):
    ax0, ay0, aw, ah = a
    bx0, by0, bw, bh = b
    ix = max(0.0, min(ax0 + aw, bx0 + bw) - max(ax0, bx0))
    iy = max(0.0, min(ay0 + ah, by0 + bh) - max(ay0, by0))
    inter = ix * iy
    union = aw * ah + bw * bh - inter
    return inter / union if union > 0 else 0.0


def score(boxes, truth):
    ious, errs, last = [], [], boxes[0]
    for b, t in zip(boxes[1:], truth[1:]):
        if b is not None:
            last = b
        ious.append(iou(b, t) if b is not None else 0.0)
        cx, cy = last[0] + last[2] / 2, last[1] + last[3] / 2
        tx, ty = t[0] + t[2] / 2, t[1] + t[3] / 2
        errs.append(((cx - tx) ** 2 + (cy - ty) ** 2) ** 0.5)
    n = max(len(ious), 1)
    return sum(ious) / n, sum(errs) / n


def run_opencv(make, frames, init):
    tracker = make()
    tracker.init(frames[0], tuple(int(v) for v in init))
    boxes = [list(init)]
    for f in frames[1:]:
        ok, b = tracker.update(f)
        boxes.append([float(v) for v in b] if ok else None)
    return boxes


def main(dirs):
    makers = {"kcf": cv2.TrackerKCF_create, "mil": cv2.TrackerMIL_create}
    print("sequence tracker ours_iou opencv_iou ours_center_px opencv_center_px")
    for d in dirs:
        truth = json.load(open(os.path.join(d, "gt.json")))["bboxes_xywh"]
        init = [float(round(v)) for v in truth[0]]
        frames = [cv2.imread(p) for p in sorted(glob.glob(os.path.join(d, "frame_*.png")))]
        for name, make in makers.items():
            ours = json.load(open(os.path.join(d, f"boxes_{name}.json")))["bboxes_xywh"]
            o_iou, o_err = score(ours, truth)
            c_iou, c_err = score(run_opencv(make, frames, init), truth)
            print(f"{os.path.basename(d)} {name} {o_iou:.3f} {c_iou:.3f} {o_err:.2f} {c_err:.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
