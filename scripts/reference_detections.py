#!/usr/bin/env python3
"""Reference YOLO-pose detections computed the way Ultralytics 8.4 predicts with an ONNX model.

Independent of the Rust code: OpenCV decodes the image (BGR -> RGB), `LetterBox` is re-stated
from ultralytics/data/augment.py (cv2.resize INTER_LINEAR, copyMakeBorder 114; `auto=True`, the
smallest stride-32 rectangle, when the model's input height and width are dynamic, as
Ultralytics' predictor does, else the model's square),
ONNX Runtime runs the model, and `non_max_suppression` + `scale_boxes`/`scale_coords` are
re-stated from ultralytics/utils/ops.py (conf 0.25, IoU 0.7, greedy NMS as torchvision).

Usage: python3 scripts/reference_detections.py MODEL IMAGE... > tests/fixtures/reference_detections.json
       (models/yolo11n-pose-dynamic.onnx > tests/fixtures/reference_detections_dynamic.json)
Needs: pip install onnxruntime opencv-python-headless numpy
"""
import json
import os
import sys

import cv2
import numpy as np
import onnxruntime as ort


def letterbox(img, new_shape=(640, 640), auto=False, stride=32):
    shape = img.shape[:2]
    r = min(new_shape[0] / shape[0], new_shape[1] / shape[1])
    new_unpad = int(round(shape[1] * r)), int(round(shape[0] * r))
    dw, dh = new_shape[1] - new_unpad[0], new_shape[0] - new_unpad[1]
    if auto:
        dw, dh = np.mod(dw, stride), np.mod(dh, stride)
    dw, dh = dw / 2, dh / 2
    if shape[::-1] != new_unpad:
        img = cv2.resize(img, new_unpad, interpolation=cv2.INTER_LINEAR)
    top, bottom = int(round(dh - 0.1)), int(round(dh + 0.1))
    left, right = int(round(dw - 0.1)), int(round(dw + 0.1))
    return cv2.copyMakeBorder(img, top, bottom, left, right, cv2.BORDER_CONSTANT, value=(114, 114, 114))


def iou(box, boxes):
    x1 = np.maximum(box[0], boxes[:, 0]); y1 = np.maximum(box[1], boxes[:, 1])
    x2 = np.minimum(box[2], boxes[:, 2]); y2 = np.minimum(box[3], boxes[:, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    area = lambda b: (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])
    return inter / (area(box) + area(boxes) - inter)


def detect(session, path, size=640, conf=0.25, iou_thres=0.7, rect=False):
    bgr = cv2.imread(path)
    h0, w0 = bgr.shape[:2]
    img = letterbox(bgr, (size, size), auto=rect)[..., ::-1].transpose(2, 0, 1)
    in_h, in_w = img.shape[1:]
    x = np.ascontiguousarray(img, dtype=np.float32)[None] / 255.0
    out = session.run(None, {session.get_inputs()[0].name: x})[0][0].T  # [A, 56]
    out = out[out[:, 4] > conf]
    boxes = np.stack([out[:, 0] - out[:, 2] / 2, out[:, 1] - out[:, 3] / 2, out[:, 0] + out[:, 2] / 2, out[:, 1] + out[:, 3] / 2], 1)
    order = np.argsort(-out[:, 4], kind="stable")
    keep = []
    while order.size:
        i = order[0]; keep.append(i)
        order = order[1:][iou(boxes[i], boxes[order[1:]]) <= iou_thres]
    # ultralytics/utils/ops.py scale_boxes / scale_coords, from the input's own shape.
    gain = min(in_h / h0, in_w / w0)
    pad_x = round((in_w - w0 * gain) / 2 - 0.1); pad_y = round((in_h - h0 * gain) / 2 - 0.1)
    persons = []
    for i in keep:
        b = boxes[i].copy(); b[[0, 2]] -= pad_x; b[[1, 3]] -= pad_y; b /= gain
        b[[0, 2]] = b[[0, 2]].clip(0, w0); b[[1, 3]] = b[[1, 3]].clip(0, h0)
        k = out[i, 5:].reshape(17, 3).copy()
        k[:, 0] = ((k[:, 0] - pad_x) / gain).clip(0, w0); k[:, 1] = ((k[:, 1] - pad_y) / gain).clip(0, h0)
        persons.append({"box_xyxy": [round(float(v), 2) for v in b], "score": round(float(out[i, 4]), 4),
                        "keypoints": [[round(float(a), 2), round(float(c), 2), round(float(s), 4)] for a, c, s in k]})
    return {"image": os.path.basename(path), "width": w0, "height": h0, "persons": persons}


def main():
    session = ort.InferenceSession(sys.argv[1], providers=["CPUExecutionProvider"])
    shape = session.get_inputs()[0].shape
    rect = not (isinstance(shape[2], int) and isinstance(shape[3], int))
    print(json.dumps({"generator": "scripts/reference_detections.py", "onnxruntime": ort.__version__, "opencv": cv2.__version__,
                      "model": os.path.basename(sys.argv[1]), "letterbox": "rect" if rect else "square",
                      "images": [detect(session, p, rect=rect) for p in sys.argv[2:]]}, indent=1))


if __name__ == "__main__":
    main()
