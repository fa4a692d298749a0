"""PNG plots of beam results (matplotlib, Agg backend): mode shapes and FRF magnitude/phase.

Example::

    plot_modes("out/modes.png", beam, modes)      # w(x) of each mode, normalised to max |w| = 1
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path, legend_axes=(), fontsize: int = 8) -> Path:
    """Legends on ``legend_axes``, tight layout, ``path`` at 120 dpi, figure closed (every PNG of
    the beam and granular-core analyses ends here)."""
    import matplotlib.pyplot as plt

    for ax in legend_axes:
        ax.legend(fontsize=fontsize)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_modes(path: Path, beam, modes) -> Path:
    """Deflection w(x) of each mode (real part, normalised), labelled with f (Hz) and eta."""
    plt = _pyplot()
    x = np.linspace(0.0, beam.length, 8 * beam.n_elements + 1)
    W = beam.deflection_operator(x)
    fig, ax = plt.subplots(figsize=(7, 4))
    for j in range(modes.vectors.shape[1]):
        w = np.real(W @ beam.normalise_shape(modes.vectors[:, j]))
        ax.plot(x * 1e3, w, label=f"{j + 1}: {modes.frequency_hz[j]:.4g} Hz, "
                                 f"η = {modes.loss_factor[j]:.3g} ({modes.kind[j]})")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("deflection w (normalised)")
    ax.set_title(f"Mode shapes, {beam.support}")
    ax.grid(alpha=0.3)
    return save_figure(fig, path, [ax], fontsize=7)


def plot_frf(path: Path, f, H, x_out, quantity: str, unit: str, peaks=()) -> Path:
    """Magnitude (log) and phase (deg) of H (n_f, n_out) against frequency (Hz)."""
    plt = _pyplot()
    fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5))
    for j, x in enumerate(x_out):
        ax_m.semilogy(f, np.abs(H[:, j]), label=f"x = {x * 1e3:g} mm")
        ax_p.plot(f, np.degrees(np.angle(H[:, j])))
    for peak in peaks:
        ax_m.axvline(peak["frequency_hz"], color="0.7", lw=0.6)
    ax_m.set_ylabel(f"|{quantity}| ({unit})" if len(unit) < 12 else f"|{quantity}|")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    ax_m.grid(alpha=0.3, which="both")
    ax_p.grid(alpha=0.3)
    return save_figure(fig, path, [ax_m])
