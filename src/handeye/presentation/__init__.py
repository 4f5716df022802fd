"""Presentation: the report, the README's generated blocks, the figures, the viewer and the GIF playback,
drawn from results and verdicts."""
