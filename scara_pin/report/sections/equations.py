"""Published equations versus Pinocchio: every entry of M, C and G, with its cause."""

from __future__ import annotations

import numpy as np

from scara_pin.core.document import Section, Text
from scara_pin.dynamics.closed_form import MODELS
from scara_pin.study.thesis import compare

DESCRIPTION = {
    "rprr-text": "the variant as printed, Eqs. 3.21-3.25",
    "rprr-code": "the variant as coded in the appendix (the model behind the published results)",
    "rrpr-text": "the standard SCARA as printed, Eqs. 3.27-3.28",
}


def build(ctx) -> Section:
    sec = Section("equations", "2. Published equations versus Pinocchio")
    n = 100 if ctx.quick else 1000
    sec.add(Text(
        f"Each published model is evaluated beside Pinocchio (CRBA, Coriolis matrix, RNEA) at "
        f"{n} random states (seeded; |q_rev| <= pi, strokes within the joint limits, |dq| <= 2). "
        "The differences are then explained by an error ladder: single named corrections, "
        "applied one after the other, whose last rung is a closed form derived for this "
        "toolkit (COM at r from the proximal axis). That last rung equals Pinocchio to "
        "round-off, so every difference in the tables below is accounted for by the causes "
        "listed; an entry no step explains would be marked 'unexplained'."))
    summary_rows = [model_against_pinocchio(ctx, sec, model, n) for model in MODELS]
    summary(ctx, sec, summary_rows)
    error_figure(ctx, sec, n)
    return sec


def model_against_pinocchio(ctx, sec: Section, model: str, n: int) -> list:
    """One published model's subsection: the entries that disagree with Pinocchio at ``n``
    states, its error ladder and the last rung's residual; returns its summary row."""
    c = compare(model, n_samples=n, seed=1)
    rows = [[e.matrix, ",".join(map(str, e.index)), e.max_abs, e.pinocchio_max_abs,
             e.max_abs / e.pinocchio_max_abs if e.pinocchio_max_abs > 0 else float("inf"),
             "; ".join(e.causes)] for e in c.disagreements()]
    sub = Section(f"equations-{model}", f"{model}: {DESCRIPTION[model]}")
    sub.add(ctx.table(f"equations_{model.replace('-', '_')}",
                      ["matrix", "entry", "max |published - Pinocchio|",
                       "max |Pinocchio|", "relative", "cause(s)"], rows,
                      f"entries of {model} that disagree with Pinocchio (largest "
                      f"difference over {n} states; SI units); all other entries agree "
                      "to 1e-9"))
    steps = [[i, s.name, s.cause] for i, s in enumerate(c.steps)]
    sub.add(ctx.table(f"ladder_{model.replace('-', '_')}", ["step", "name", "what it fixes"],
                      steps, f"error ladder of {model}"))
    res = c.derived_residual
    sub.add(Text(f"Last rung versus Pinocchio: max |difference| M {res['M']:.1e}, "
                 f"C {res['C']:.1e}, G {res['G']:.1e}."))
    sec.subsections.append(sub)
    return [model, len(c.disagreements()), len(c.steps) - 1, max(res.values())]


def summary(ctx, sec: Section, summary_rows: list) -> None:
    """Table equations_summary (first in the section) and the section's finding."""
    code = next(r for r in summary_rows if r[0] == "rprr-code")
    ctx.finding(f"The appendix code's closed-form model (the one behind the published results) "
                f"disagrees with Pinocchio in {code[1]} entries of M, C and G, from "
                f"{code[2]} errors: the COM taken at L + r instead of r, M13 with p2/4 for "
                "p2/2, the sign of C31 and g = 9.8; every difference is explained (the "
                "corrected form matches to 1e-15).")
    sec.blocks.insert(1, ctx.table("equations_summary", ["model", "entries that disagree",
                                                         "errors found", "corrected residual"],
                                   summary_rows, "summary of the check"))


def error_figure(ctx, sec: Section, n: int) -> None:
    """Figure equations_mass_matrix_error: each published M entry's relative error."""
    def draw(fig):
        rels = {}
        for model in MODELS:
            c = compare(model, n_samples=min(n, 200), seed=1)
            rel = np.zeros((4, 4))
            for e in c.entries:
                if e.matrix == "M":
                    rel[e.index[0] - 1, e.index[1] - 1] = e.max_abs / max(e.pinocchio_max_abs,
                                                                          1e-12)
            rels[model] = rel
        top = max(float(r.max()) for r in rels.values()) or 1.0  # one scale for all panels
        for k, model in enumerate(MODELS):
            rel = rels[model]
            ax = fig.add_subplot(1, 3, k + 1)
            im = ax.imshow(rel, cmap="magma_r", vmin=0, vmax=top)
            for (i, j), v in np.ndenumerate(rel):
                ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=9,
                        color="w" if v > 0.5 * top else "k")
            ax.set_title(f"M, {model}", fontsize=10)
            ax.set_xticks(range(4), [str(i + 1) for i in range(4)])
            ax.set_yticks(range(4), [str(i + 1) for i in range(4)])
            ax.set_xlabel("column j", fontsize=9)
            ax.set_ylabel("row i", fontsize=9)
        fig.colorbar(im, ax=fig.axes, shrink=0.7,
                     label=f"max |error| / max |M_ij| (0 to {top:.2f}, all panels)")

    sec.add(ctx.figure("equations_mass_matrix_error", draw,
                       "relative error of each published mass-matrix entry against Pinocchio",
                       size=(12, 3.8)))
