"""The viz layer: every figure (runs, zero dynamics, studies) and meshcat
playback, live or as one self-contained HTML file."""
