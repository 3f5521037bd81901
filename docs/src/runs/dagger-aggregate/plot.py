# Draws validation.png from the CSVs of dagger-alone/ and dagger-aggregate/ (matplotlib; run from the repository root).
import csv, matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
fig, ax = plt.subplots(figsize=(6, 3.4), dpi=100)
for name, label, style in [("dagger-alone", "distill.toml", "--"), ("dagger-aggregate", "distill-aggregate.toml", "-")]:
    for s, c in zip((1, 2, 3), ("C0", "C1", "C2")):
        rows = list(csv.DictReader(open(f"docs/src/runs/{name}/s{s}/eval-train-validation.csv")))
        ax.plot([float(r["wall_s"]) for r in rows], [100 * float(r["completion"]) for r in rows], style, color=c, marker=".", label=f"{label} seed {s}")
ax.axhline(80, color="grey", lw=0.8)
ax.axvline(180, color="grey", lw=0.8, ls=":")
ax.set_xlabel("wall-clock, s (alone on 2 cores)")
ax.set_ylabel("validation completion, %")
ax.set_title("DAgger from the oracle: 30 validation episodes of train", fontsize=9)
ax.legend(fontsize=6, ncol=2)
fig.tight_layout()
fig.savefig("docs/src/runs/dagger-aggregate/validation.png")
