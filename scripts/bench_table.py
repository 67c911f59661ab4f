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
    ("depth", "abs_error_mm.median_mm", "depth med mm", "{:.2f}"),
    ("depth", "within_1mm", "depth ≤1mm", "{:.0%}"),
    ("depth", "completeness", "depth compl", "{:.0%}"),
    ("depth", "off_by_more_than_5mm", "depth >5mm", "{:.1%}"),
    ("fused", "mean_mm", "fused mean mm", "{:.2f}"),
    ("mesh", "accuracy_mm.mean_mm", "mesh acc mm", "{:.2f}"),
    ("mesh", "accuracy_mm.p95_mm", "acc p95 mm", "{:.2f}"),
    ("mesh", "hausdorff_mm", "Hausdorff mm", "{:.1f}"),
    ("mesh", "completeness_1mm", "compl@1mm", "{:.2f}"),
    ("mesh", "fscore_1mm.fscore", "F@1mm", "{:.2f}"),
    ("mesh", "fscore_2mm.fscore", "F@2mm", "{:.2f}"),
    # What 2 or more GT views show (eval's by_sight): the GT surface on the hand, and the mesh
    # whose closest GT point is seen or that the views see through; the mesh there.
    ("mesh", "by_sight.seen_gt_fraction", "seen GT share", "{:.0%}"),
    ("mesh", "by_sight.seen_rec_fraction", "seen mesh share", "{:.0%}"),
    ("mesh", "by_sight.seen.accuracy_mm.mean_mm", "seen acc mm", "{:.2f}"),
    ("mesh", "by_sight.seen.completeness_1mm", "seen compl@1mm", "{:.2f}"),
    ("mesh", "by_sight.seen.fscore_1mm.fscore", "seen F@1mm", "{:.2f}"),
    ("mesh", "topology.watertight", "watertight", "{}"),
    ("mesh", "topology.genus", "genus", "{}"),
    ("mesh", "finger_separation.min_separated", "fingers apart", "{:.0%}"),
    ("mesh", "finger_separation.min_separated_wide", "apart (gaps ≥2mm)", "{:.0%}"),
    ("masks", "iou_median", "mask IoU", "{:.2f}"),
    ("keypoints2d", "detected_fraction", "2D detected", "{:.0%}"),
    ("keypoints2d", "median_error_fraction", "2D err", "{:.1%}"),
    ("joints", "mpjpe_mm", "MPJPE mm", "{:.1f}"),
    ("joints", "pck_10mm", "PCK@10", "{:.2f}"),
    ("joints", "handedness_correct", "side ok", "{}"),
    ("skeleton", "mpjpe_mm", "skel MPJPE mm", "{:.1f}"),
    ("texture", "psnr_db_median", "PSNR dB", "{:.1f}"),
    ("texture", "ssim_mean", "SSIM", "{:.2f}"),
]
# The anchors beside each capture's first run: (column title, file under WS/anchors, key, format).
MAPPER_ANCHOR = [
    ("registered", "registered_fraction", "{:.0%}"),
    ("rot med °", "rotation_error_deg.median_deg", "{:.3f}"),
    ("centre med mm", "centre_error_mm.median_mm", "{:.2f}"),
    ("centre max mm", "centre_error_mm.max_mm", "{:.2f}"),
    ("reproj px", "mean_reprojection_error_px", "{:.2f}"),
]
MESH_ANCHOR = [
    ("acc mm", "accuracy_mm.mean_mm", "{:.2f}"),
    ("acc median mm", "accuracy_mm.median_mm", "{:.2f}"),
    ("F@1mm", "fscore_1mm.fscore", "{:.2f}"),
    ("Hausdorff mm", "hausdorff_mm", "{:.1f}"),
    ("compl@1mm", "completeness_1mm", "{:.2f}"),
    ("F@2mm", "fscore_2mm.fscore", "{:.2f}"),
    ("watertight", "topology.watertight", "{}"),
    ("components", "topology.num_components", "{}"),
    ("genus", "topology.genus", "{}"),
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


def fmt_value(fmt, value):
    return fmt.format(value) if isinstance(value, (int, float)) else "—"


def read_seconds(path):
    try:
        with open(path) as f:
            return float(f.read().strip())
    except (OSError, ValueError):
        return None


def load_anchors(ws):
    anchors = os.path.join(ws, "anchors")
    mapper = load(os.path.join(anchors, "mapper_eval.json"))
    mapper_manifest = load(os.path.join(anchors, "mapper", "manifest.json"))
    sfm = (mapper_manifest or {}).get("stages", {}).get("sfm", {})
    return {"mapper_eval": mapper,
            "mapper_seconds": sfm.get("duration_s") if sfm.get("status") == "done" else None,
            "mapper_summary": sfm.get("summary", {}),
            "poisson_eval": load(os.path.join(anchors, "poisson_eval.json")),
            "poisson_seconds": read_seconds(os.path.join(anchors, "poisson_seconds.txt")),
            "holdout_eval": load(os.path.join(anchors, "holdout_eval.json")),
            "visibility_eval": load(os.path.join(anchors, "visibility_eval.json")),
            "visibility_seconds": stage_seconds(os.path.join(anchors, "visibility", "manifest.json"), "mesh")}


def stage_seconds(manifest_path, stage):
    record = (load(manifest_path) or {}).get("stages", {}).get(stage, {})
    return record.get("duration_s") if record.get("status") == "done" else None


def ratio(a, b):
    return f"{a / b:.2f}" if isinstance(a, (int, float)) and isinstance(b, (int, float)) and b > 0 else "—"


def ran_global(sfm_summary):
    """Whether this sfm run was asked for the global mapper (it may have fallen back)."""
    if "mapper" in sfm_summary:
        return sfm_summary["mapper"] == "global"
    return bool(sfm_summary.get("global"))  # older summaries: only a global run filled it


def anchor_tables(rows):
    lines = ["## Anchors (same inputs, same run)", "",
             "Mappers, from the same matched database: `colmap mapper` (`sfm.mapper=incremental`) against "
             "handrig's global mapper (`sfm.mapper=global`, the default since session 5; it falls back to "
             "`colmap mapper` when its self-checks fail: 'used' says which one produced the model). The "
             "default runs in the pipeline, the other as the anchor. Ratio = global s / colmap s.", ""]
    notes = []
    header = ["capture", "colmap s", "global s", "ratio", "used"]
    for title, _, _ in MAPPER_ANCHOR:
        header += [f"{title} colmap", f"{title} global"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        a = r["anchors"]
        # The anchor runs the mapper that is not the default: find which side is which.
        main = {"eval": (r["eval"] or {}).get("sfm", {}), "seconds": r["stage_seconds_run1"].get("sfm"),
                "summary": r["sfm_summary"]}
        anchor = {"eval": (a["mapper_eval"] or {}).get("sfm", {}), "seconds": a["mapper_seconds"],
                  "summary": a["mapper_summary"]}
        glob, colmap = (anchor, main) if ran_global(anchor["summary"]) else (main, anchor)
        used = str(glob["summary"].get("mapper_used", "—"))
        cells = [r["capture"], fmt_value("{:.1f}", colmap["seconds"]), fmt_value("{:.1f}", glob["seconds"]),
                 ratio(glob["seconds"], colmap["seconds"]), used]
        fell_back = used != "global"
        for _, key, fmt in MAPPER_ANCHOR:
            cells += [fmt_value(fmt, lookup(colmap["eval"], key)),
                      "fell back" if fell_back else fmt_value(fmt, lookup(glob["eval"], key))]
        lines.append("| " + " | ".join(cells) + " |")
        if fell_back and glob["summary"]:
            g = glob["summary"].get("global", {})
            notes.append(f"{r['capture']}: the global mapper registered {g.get('registered', '?')} of "
                         f"{glob['summary'].get('total', '?')} images ({glob['summary'].get('fallback_reason', '')}), "
                         "so the sfm stage used `colmap mapper`; 'global s' includes both mappers.")
    lines += [""] + [f"- {n}" for n in notes]
    lines += ["", "Meshers, from the same `segment/hand_points.ply`: handrig's mesh stage with "
              "`mesh.method=poisson` (the default, the run's own) and `mesh.method=visibility` (Delaunay "
              "tetrahedra labelled by a minimum cut over the lines of sight, Labatut et al. 2009; the mesh "
              "stage again in a copy of the workspace), both bounded by the masks' visual hull, free space, "
              "the finger tubes, the table and the wrist cut on a genus-0 grid, then marching cubes and "
              "decimation; and stock `colmap poisson_mesher` (depth 13, trim 5: its default trim 10 leaves "
              "no face on a hand's cloud). All evaluated after the same wrist cut. Ratio = handrig Poisson s "
              "/ colmap s.", ""]
    header = ["capture", "poisson s", "visibility s", "colmap s", "ratio"]
    for title, _, _ in MESH_ANCHOR:
        header += [f"{title} poisson", f"{title} visibility", f"{title} colmap"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        a, ev = r["anchors"], r["eval"] or {}
        vis = (a["visibility_eval"] or {}).get("mesh", {})
        theirs = (a["poisson_eval"] or {}).get("mesh", {})
        cells = [r["capture"], fmt_value("{:.1f}", r["stage_seconds_run1"].get("mesh")),
                 fmt_value("{:.1f}", a["visibility_seconds"]), fmt_value("{:.1f}", a["poisson_seconds"]),
                 ratio(r["stage_seconds_run1"].get("mesh"), a["poisson_seconds"])]
        for _, key, fmt in MESH_ANCHOR:
            cells += [fmt_value(fmt, lookup(ev.get("mesh", {}), key)), fmt_value(fmt, lookup(vis, key)),
                      fmt_value(fmt, lookup(theirs, key))]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Texture on views it did not see: the texture stage again with `texture.holdout_every=5` "
              "(every 5th view by name left out) in a copy of the workspace; PSNR and SSIM on the interior GT "
              "hand pixels (3x3 all hand: silhouette pixels mix hand and table) of the held-out views, beside "
              "the run's own (all views textured, every view scored).", ""]
    header = ["capture", "PSNR dB run", "SSIM run", "held out", "PSNR dB held out", "min PSNR held out",
              "SSIM held out", "PSNR dB used (hold-out run)"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        ours = (r["eval"] or {}).get("texture", {})
        hold = ((r["anchors"]["holdout_eval"] or {}).get("texture", {}))
        held = hold.get("held_out", {})
        cells = [r["capture"], fmt_value("{:.1f}", ours.get("psnr_db_median")),
                 fmt_value("{:.2f}", ours.get("ssim_mean")), fmt_value("{}", held.get("views")),
                 fmt_value("{:.1f}", held.get("psnr_db_median")), fmt_value("{:.1f}", held.get("psnr_db_min")),
                 fmt_value("{:.2f}", held.get("ssim_mean")), fmt_value("{:.1f}", hold.get("psnr_db_median"))]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def done_stage_values(run, key):
    """{stage: record[key]} over the run's finished stages whose record has the key."""
    stages = (run["manifest"] or {}).get("stages", {})
    return {s: stages[s][key] for s in STAGES
            if stages.get(s, {}).get("status") == "done" and key in stages[s]}


def median_per_stage(per_run):
    return {s: statistics.median([t[s] for t in per_run if s in t])
            for s in STAGES if any(s in t for t in per_run)}


def main():
    out, cores, entries = sys.argv[1], sys.argv[2], sys.argv[3:]
    captures = {}
    for entry in entries:
        name, views, pose, ws = entry.split(":", 3)
        c = captures.setdefault(name, {"views": int(views), "pose": pose, "runs": []})
        c["runs"].append({"manifest": load(os.path.join(ws, "manifest.json")),
                          "eval": load(os.path.join(ws, "eval.json")),
                          "load": read_load(os.path.join(ws, "load.txt")),
                          "anchors": load_anchors(ws)})
    rows = []
    for name, c in captures.items():
        per_run = [done_stage_values(r, "duration_s") for r in c["runs"]]
        times = median_per_stage(per_run)
        cpu_times = median_per_stage([done_stage_values(r, "cpu_s") for r in c["runs"]])
        rss = [max((s.get("peak_rss_mb", 0) for s in r["manifest"]["stages"].values()), default=0)
               for r in c["runs"] if r["manifest"]]
        loads = [r["load"] for r in c["runs"] if r["load"] is not None]
        rows.append({"capture": name, "views": c["views"], "pose": c["pose"], "runs": len(c["runs"]),
                     "load": statistics.mean(loads) if loads else None,
                     "stage_seconds": times, "stage_seconds_run1": per_run[0],
                     "stage_cpu_seconds": cpu_times,
                     "total_seconds": sum(times.values()),
                     "peak_rss_mb": max(rss, default=0), "eval": c["runs"][0]["eval"],
                     "sfm_summary": (c["runs"][0]["manifest"] or {}).get("stages", {}).get("sfm", {})
                                    .get("summary", {}),
                     "anchors": c["runs"][0]["anchors"]})
    with open(out + ".json", "w") as f:
        json.dump({"cores": int(cores), "captures": rows}, f, indent=2)

    done_stages = [s for s in STAGES if any(s in r["stage_seconds"] for r in rows)]
    lines = [f"# handrig benchmark ({os.path.basename(out)}, {cores} cores)", "",
             "Synthetic captures at 1600×1200 (`handrig synth`, seed 1), `configs/default.yaml`, every "
             "stage. Times are medians over the runs; 'load' is the machine's 1-minute load average "
             "around the runs (above the core count, other work slowed them down). Accuracy is from "
             "the first run (`handrig eval`, after the Sim3 alignment to the ground truth); '—' is a "
             "metric that was not measured (its stage failed or the GT has no such data).", "",
             "## Time per stage (s) and peak memory", ""]
    header = ["capture", "runs", "load"] + done_stages + ["total s", "peak MB"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        cells = [f"{r['capture']} ({r['pose']}, {r['views']})", str(r["runs"]),
                 fmt_value("{:.1f}", r["load"])]
        cells += [fmt_value("{:.1f}", r["stage_seconds"].get(s)) for s in done_stages]
        cells += [f"{r['total_seconds']:.1f}", f"{r['peak_rss_mb']:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    cpu_stages = [s for s in STAGES if any(s in r["stage_cpu_seconds"] for r in rows)]
    if cpu_stages:
        lines += ["", "## CPU time per stage (s)", "",
                  "User + system time of handrig's threads and of the programs it ran (COLMAP), medians "
                  "over the runs. Other work on the machine changes it little, unlike the wall times "
                  "above: for a stage that keeps every core busy, CPU s / cores is about its wall time "
                  "on an idle machine.", ""]
        header = ["capture"] + cpu_stages + ["total CPU s"]
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for r in rows:
            cpu = r["stage_cpu_seconds"]
            cells = [r["capture"]] + [fmt_value("{:.1f}", cpu.get(s)) for s in cpu_stages]
            cells.append(f"{sum(cpu.values()):.1f}")
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## Accuracy against ground truth", "",
              "'seen' columns (eval's mesh.by_sight): the GT hand surface that two or more GT "
              "views show, and the part of the mesh whose closest GT point is seen or that two or "
              "more views see through (a web between fingers counts); the mesh's accuracy there. "
              "The rest (the palm's underside, the pads on the table, surface seen in one view) "
              "the mesh can only guess.", ""]
    header = ["capture"] + [m[2] for m in METRICS]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        cells = [r["capture"]]
        for section, key, _, fmt in METRICS:
            cells.append(fmt_value(fmt, lookup((r["eval"] or {}).get(section, {}), key)))
        lines.append("| " + " | ".join(cells) + " |")
    lines += [""] + anchor_tables(rows)
    with open(out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
