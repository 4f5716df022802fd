"""Presentation: the report, the generated Markdown blocks of the README and the docs, the figures, the viewer and the GIF playback,
drawn from results and verdicts."""
