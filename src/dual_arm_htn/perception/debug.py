"""Debug picture of a perception result: the camera image with every blob's outline, its id, its most
probable shape and that probability (and its normalised entropy)."""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

from dual_arm_htn.perception.belief import normalized_entropy


def draw_debug(
    rgb: np.ndarray,
    blobs: Sequence,
    S: np.ndarray,
    P: np.ndarray,
    cols: Sequence[str],
    scale: int = 2,
) -> np.ndarray:
    """Draw blobs, labels and probabilities on a copy of the image.

    :param rgb: HxWx3 uint8 RGB camera image.
    :param blobs: :class:`~dual_arm_htn.perception.perceiver.BlobObservation` list; row i of S and P
        belongs to blobs[i].
    :param S: similarity matrix (len(blobs), len(cols)).
    :param P: its scaling, same shape.
    :param cols: shape names of the columns.
    :param scale: integer upscaling of the picture so that the labels are legible.
    :returns: (scale*H, scale*W, 3) uint8 RGB image.
    """
    S = np.asarray(S, dtype=float)
    P = np.asarray(P, dtype=float)
    if S.shape != P.shape or S.shape != (len(blobs), len(cols)):
        raise ValueError(f"S {S.shape}, P {P.shape} must both be (len(blobs), len(cols))")
    img = cv2.resize(
        np.ascontiguousarray(rgb), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST
    )
    font = cv2.FONT_HERSHEY_SIMPLEX
    for i, b in enumerate(blobs):
        contour = (np.asarray(b.contour_px) * scale + scale / 2.0).astype(np.int32)
        cv2.polylines(img, [contour.reshape(-1, 1, 2)], True, (255, 255, 255), 1, cv2.LINE_AA)
        if len(cols):
            j = int(np.argmax(P[i]))
            try:
                h = normalized_entropy(P[i], S[i] > 0)
            except ValueError:
                h = float("nan")
            lines = [f"{b.id} {cols[j]}", f"p={P[i, j]:.2f} H={h:.2f}"]
        else:
            lines = [f"{b.id}"]
        u, v = (np.asarray(b.centroid_px) * scale).astype(int)
        y = int(contour[:, 1].max()) + 12
        for k, text in enumerate(lines):
            org = (int(u) - 30, y + 12 * k)
            cv2.putText(img, text, org, font, 0.38, (0, 0, 0), 3, cv2.LINE_AA)
            cv2.putText(img, text, org, font, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
    return img
