"""Basis functions beta(x) for the adaptive element, eq 6 / eq 74: u_ad = W^T beta(x).

Every basis here is *separable*: element i is either the constant 1 or a scalar function of one
state x[index_i], with distinct indices. Then the Jacobian beta_x = d beta / dx (s x n) has at most
one non-zero per row, and beta_x beta_x^T (the ALR term of eqs 33 and 153) is diagonal. The laws
use that to solve the implicit eq 153 exactly with elementwise arithmetic every frame.
"""

from __future__ import annotations

import numpy as np

_KINDS = ("sigmoid", "linear")


class SeparableBasis:
    """beta(x) = [1 (if bias), f(x[i]) for i in indices], f the sigmoid or the identity.

    Sigmoid (Section 4.7): f(x) = (1 - e^-x) / (1 + e^-x) = tanh(x / 2), f'(x) = (1 - f^2) / 2.
    Linear (Section 4.6.1): f(x) = x.

    Args:
        n_states: n, length of the state vector x the basis reads.
        indices: which states enter the basis (distinct, 0 <= i < n).
        kind: "sigmoid" or "linear".
        bias: prepend the constant element 1.
    """

    def __init__(self, n_states: int, indices: tuple[int, ...] | list[int], kind: str = "sigmoid",
                 bias: bool = True) -> None:
        idx = tuple(int(i) for i in indices)
        if kind not in _KINDS:
            raise ValueError(f"basis kind {kind!r} unknown; known: {', '.join(_KINDS)}")
        if len(set(idx)) != len(idx) or any(i < 0 or i >= n_states for i in idx):
            raise ValueError(f"basis indices {idx} must be distinct states in 0..{n_states - 1}")
        self.n_states = int(n_states)
        self.indices = idx
        self.kind = kind
        self.bias = bool(bias)
        self.offset = 1 if bias else 0
        self.size = self.offset + len(idx)
        self._idx = np.array(idx, dtype=np.intp)
        contiguous = len(idx) > 0 and idx == tuple(range(idx[0], idx[0] + len(idx)))
        self._sel = slice(idx[0], idx[0] + len(idx)) if contiguous else self._idx
        self._beta = np.zeros(self.size)
        self._deriv = np.zeros(self.size)
        if bias:
            self._beta[0] = 1.0
        # views and 0-d constants, so that a frame costs no slicing or float conversions
        self._f = self._beta[self.offset:]
        self._df = self._deriv[self.offset:]
        self._df_col = self._df[:, None]
        self._half = np.array(0.5)
        self._minus_half = np.array(-0.5)

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """beta(x), shape (s,): an internal buffer, copy it to keep it past the next call."""
        f = self._f
        if self.kind == "sigmoid":
            np.multiply(x[self._sel], self._half, out=f)
            np.tanh(f, out=f)
        else:
            f[...] = x[self._sel]
        return self._beta

    def derivative(self) -> np.ndarray:
        """d beta_i / d x[index_i] at the last evaluated x, shape (s,) (0 for the bias element)."""
        f, d = self._f, self._df
        if self.kind == "sigmoid":
            np.multiply(f, f, out=d)
            d *= self._minus_half
            d += self._half
        else:
            d.fill(1.0)
        return self._deriv

    def jacobian_times(self, mat: np.ndarray, out: np.ndarray) -> np.ndarray:
        """beta_x @ mat at the last evaluated x, into `out` (s, k); mat is (n, k)."""
        if self.offset:
            out[: self.offset] = 0.0
        np.multiply(self._df_col, mat[self._sel], out=out[self.offset:])
        return out

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Dense beta_x(x) = d beta / d x, shape (s, n) (for checks; the laws use `derivative`)."""
        self.evaluate(x)
        d = self.derivative()
        jac = np.zeros((self.size, self.n_states))
        jac[self.offset + np.arange(len(self.indices)), self._idx] = d[self.offset:]
        return jac

    def to_dict(self) -> dict:
        return {"n_states": self.n_states, "indices": list(self.indices), "kind": self.kind,
                "bias": self.bias}

    @classmethod
    def from_dict(cls, data: dict) -> SeparableBasis:
        return cls(data["n_states"], data["indices"], data["kind"], data["bias"])
