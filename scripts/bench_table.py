"""Aggregates bench runs (manifest.json + eval.json per workspace) into JSON and a Markdown table.

usage: bench_table.py OUT_PREFIX CORES NAME:VIEWS:POSE:WORKSPACE ...
Times are medians over the runs of a capture; accuracy is from the first run that has it.
"""
import json
import os
import statistics
import sys

STAGES = ["ingest", "features", "matching", "sfm", "undistort", "keypoints2d", "mvs", "fusion",
          "keypoints3d", "segment", "mesh", "skeleton", "skin", "texture", "export"]
# (section, key, column title, format)
METRICS = [
    ("sfm", "registered_fraction", "registered", "{:.0%}"),
    ("sfm", "mean_reprojection_error_px", "reproj px", "{:.2f}"),
    ("sfm", "rotation_error_deg.median_deg", "rot med °", "{:.3f}"),
    ("sfm", "centre_error_mm.median_mm", "centre med mm", "{:.2f}"),
    ("sfm", "centre_error_mm.max_mm", "centre max mm", "{:.2f}"),
    ("depth", "within_2mm", "depth ≤2mm", "{:.0%}"),
    ("mesh", "accuracy_mm.mean_mm", "mesh acc mm", "{:.2f}"),
    ("mesh", "fscore_2mm.fscore", "F@2mm", "{:.2f}"),
    ("joints", "mpjpe_mm", "MPJPE mm", "{:.1f}"),
    ("texture", "psnr_db", "PSNR dB", "{:.1f}"),
]


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def read_load(path):
    """Mean of the load averages recorded before and after a run, or None."""
    try:
        with open(path) as f:
            values = [float(v) for v in f.read().split()]
        return sum(values) / len(values) if values else None
    except (OSError, ValueError):
        return None


def lookup(section, dotted):
    value = section
    for part in dotted.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def main():
    out, cores, entries = sys.argv[1], sys.argv[2], sys.argv[3:]
    captures = {}
    for entry in entries:
        name, views, pose, ws = entry.split(":", 3)
        c = captures.setdefault(name, {"views": int(views), "pose": pose, "runs": []})
        c["runs"].append({"manifest": load(os.path.join(ws, "manifest.json")),
                          "eval": load(os.path.join(ws, "eval.json")),
                          "load": read_load(os.path.join(ws, "load.txt"))})
    rows = []
    for name, c in captures.items():
        times = {}
        for stage in STAGES:
            values = [r["manifest"]["stages"][stage]["duration_s"] for r in c["runs"]
                      if r["manifest"] and r["manifest"]["stages"].get(stage, {}).get("status") == "done"]
            if values:
                times[stage] = statistics.median(values)
        rss = [max((s.get("peak_rss_mb", 0) for s in r["manifest"]["stages"].values()), default=0)
               for r in c["runs"] if r["manifest"]]
        evaluation = next((r["eval"] for r in c["runs"] if r["eval"]), None)
        loads = [r["load"] for r in c["runs"] if r["load"] is not None]
        rows.append({"capture": name, "views": c["views"], "pose": c["pose"], "runs": len(c["runs"]),
                     "load": statistics.mean(loads) if loads else None,
                     "stage_seconds": times, "total_seconds": sum(times.values()),
                     "peak_rss_mb": max(rss, default=0), "eval": evaluation})
    with open(out + ".json", "w") as f:
        json.dump({"cores": int(cores), "captures": rows}, f, indent=2)

    done_stages = [s for s in STAGES if any(s in r["stage_seconds"] for r in rows)]
    header = (["capture", "runs", "load"] + [f"{s} s" for s in done_stages] + ["total s", "peak MB"] +
              [m[2] for m in METRICS])
    lines = [f"# handrig benchmark ({os.path.basename(out)}, {cores} cores)", "",
             "Synthetic captures at 1600×1200 (`handrig synth`, seed 1), `configs/default.yaml`. "
             "Times are medians over the runs; 'load' is the machine's 1-minute load average around the "
             "runs (above the core count, other work slowed them down); '—' is a metric whose stage "
             "is not built yet.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        cells = [f"{r['capture']} ({r['pose']}, {r['views']})", str(r["runs"]),
                 f"{r['load']:.1f}" if r["load"] is not None else "?"]
        cells += [f"{r['stage_seconds'][s]:.1f}" if s in r["stage_seconds"] else "—" for s in done_stages]
        cells += [f"{r['total_seconds']:.1f}", f"{r['peak_rss_mb']:.0f}"]
        for section, key, _, fmt in METRICS:
            value = lookup((r["eval"] or {}).get(section, {}), key)
            cells.append(fmt.format(value) if isinstance(value, (int, float)) else "—")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Anchors: `colmap mapper` is today's only mapper (handrig's global mapper, issue 9, "
              "will be benched against it here); `colmap poisson_mesher` vs handrig's mesher comes with "
              "the mesh stage (issue 6)."]
    with open(out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
