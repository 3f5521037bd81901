# Draws validation.png from s4/, s5/, s6/ here and in ../mastery-1ep/ (matplotlib; run from
# the repository root): completion on 30 validation episodes of `train` against the
# training's wall-clock for `mastery-1ep.toml`, each seed alone on the 2 cores: seeds 4-9 on
# the Zen 5 VM (solid) and seeds 4-6 on the AVX2 AMD VM of 2026-12-22 (dashed).
import csv, matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=90)
for run, ls, name, seeds in (("mastery-1ep-zen5", "-", "Zen 5", "456789"), ("mastery-1ep", "--", "AVX2 VM", "456")):
    for s in seeds:
        c = f"C{int(s) - 4}"
        rows = list(csv.DictReader(open(f"docs/src/runs/{run}/s{s}/eval-train-validation.csv")))
        rows.sort(key=lambda r: int(r["iteration"]))
        ax.plot([float(r["wall_s"]) / 60 for r in rows], [100 * float(r["completion"]) for r in rows],
                ls=ls, lw=1.2 if ls == "-" else 0.9, color=c, label=f"{name}, seed {s}")
ax.axhline(80, color="grey", lw=0.8, ls="--")
ax.axvline(10, color="grey", lw=0.8, ls=":")
ax.set_xlabel("training wall-clock, min (2 cores, nothing else running)")
ax.set_ylabel("validation completion, %")
ax.set_title("mastery-1ep.toml (PPO, both auxiliary losses, no teacher) on two machines", fontsize=9)
ax.set_xlim(0, 11)
ax.set_ylim(0, 100)
ax.legend(fontsize=7, ncol=2)
fig.tight_layout()
fig.savefig("docs/src/runs/mastery-1ep-zen5/validation.png")
