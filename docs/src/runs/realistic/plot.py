# Draws validation.png from the validation CSVs of realistic-s1/, -s2/ and -s3/
# (matplotlib; run from the repository root): success rate on 30 validation episodes of
# each training-family scenario against environment steps; stage 2 continues stage 1's
# iteration 40 (102,400 steps), stage 3 stage 2's iteration 20 (153,600 steps).
import csv, os, matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
fig, ax = plt.subplots(figsize=(6.4, 3.4), dpi=100)
base = "docs/src/runs"
for k, (s, c) in enumerate(zip(("walk", "hairpin", "crowd", "lookalike", "clutter", "paper"), ("C0", "C1", "C2", "C3", "C4", "C5"))):
    for stage, style, offset in (("realistic-s1", "-", 0), ("realistic-s2", "--", 102400), ("realistic-s3", ":", 153600)):
        p = f"{base}/{stage}/validation-{s}.csv"
        if not os.path.exists(p):
            continue
        rows = list(csv.DictReader(open(p)))
        xs = [(int(r["global_step"]) + offset) / 1000 for r in rows]
        ax.plot(xs, [100 * float(r["sr"]) for r in rows], style, color=c, marker=".",
                label=f"realistic-{s}" if stage == ("realistic-s3" if s == "paper" else "realistic-s1") else None)
ax.set_xlabel("environment steps, thousands (stage 1 solid, 2 dashed, 3 dotted)")
ax.set_ylabel("validation SR, %")
ax.set_title("DAgger from the oracle on the realistic family: 30 validation episodes each", fontsize=9)
ax.set_ylim(0, 100)
ax.legend(fontsize=7, ncol=3)
fig.tight_layout()
fig.savefig(f"{base}/realistic/validation.png")
