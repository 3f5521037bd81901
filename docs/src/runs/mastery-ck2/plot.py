# Draws validation.png from s4/, s5/, s6/ (matplotlib; run from the repository root):
# completion on 30 validation episodes of `train` against the training's wall-clock, for
# `tracking-bench/configs/mastery-ck2.toml`, seeds 4, 5 and 6 (seed 5 resumed from iteration 44 to
# 70 with a CI run beside it: its wall-clock from there on is inflated).
import csv, matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
fig, ax = plt.subplots(figsize=(6.4, 3.2), dpi=90)
base = "docs/src/runs/mastery-ck2"
for s, c in (("4", "C0"), ("5", "C1"), ("6", "C2")):
    rows = list(csv.DictReader(open(f"{base}/s{s}/eval-train-validation.csv")))
    rows.sort(key=lambda r: int(r["iteration"]))
    ax.plot([float(r["wall_s"]) / 60 for r in rows], [100 * float(r["completion"]) for r in rows],
            marker=".", color=c, label=f"seed {s}")
ax.axhline(80, color="grey", lw=0.8, ls="--")
ax.axvline(10, color="grey", lw=0.8, ls=":")
ax.set_xlabel("training wall-clock, min (2 cores, nothing else running)")
ax.set_ylabel("validation completion, %")
ax.set_title("mastery-ck2.toml: PPO with both auxiliary losses, no teacher", fontsize=9)
ax.set_ylim(0, 100)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(f"{base}/validation.png")
