"""What a run leaves: summary.json, figures, trace.npz, run.rrd, run.mp4."""
