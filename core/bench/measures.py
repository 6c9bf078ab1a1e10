"""Measures beyond the exact judge: the paper's CLIP similarity and a Fréchet distance.

``clip_s`` is the paper's measure in our vision-language space: the cosine between the
embedding of the result's rendered sketch and the target (E_T(T') in text mode, E_I(I')
in sketch mode). ``fd`` stands in for the paper's FID, whose Inception weights cannot be
had offline: a Fréchet distance between Gaussian fits of the embeddings of the results'
sketches and of held-out dataset sketches. With a few dozen results per method, a full
512-dimensional covariance is singular, so both sets are projected on the reference set's
top ``FD_COMPONENTS`` principal axes first; compare fd values only within one run.
"""

from __future__ import annotations

import numpy as np

FD_COMPONENTS = 8


class FrechetReference:
    """Mean, covariance and principal axes of the reference embeddings."""

    def __init__(self, embeddings: np.ndarray, components: int = FD_COMPONENTS):
        x = np.asarray(embeddings, np.float64)
        self.mean = x.mean(axis=0)
        _, _, vt = np.linalg.svd(x - self.mean, full_matrices=False)
        self.axes = vt[: min(components, len(vt))]
        p = (x - self.mean) @ self.axes.T
        self.mu, self.cov = p.mean(axis=0), np.cov(p, rowvar=False)

    def distance(self, embeddings: np.ndarray) -> float:
        """Fréchet distance ||μ₁ − μ₂||² + Tr(Σ₁ + Σ₂ − 2(Σ₁Σ₂)^½) in the projected space."""
        p = (np.asarray(embeddings, np.float64) - self.mean) @ self.axes.T
        if len(p) < 2:
            return float("nan")
        mu, cov = p.mean(axis=0), np.cov(p, rowvar=False)
        # Tr((Σ₁Σ₂)^½) = Σ √λ(Σ₁^½ Σ₂ Σ₁^½): symmetric, so it stays real and exact for singular Σ₂
        w, v = np.linalg.eigh(self.cov)
        half = (v * np.sqrt(np.clip(w, 0.0, None))) @ v.T
        root_trace = float(np.sum(np.sqrt(np.clip(np.linalg.eigvalsh(half @ cov @ half), 0.0, None))))
        return float(np.sum((mu - self.mu) ** 2) + np.trace(self.cov) + np.trace(cov) - 2.0 * root_trace)


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return float(a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))
