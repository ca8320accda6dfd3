"""Data other tools saved, read into arrays: `renderdoc` for RenderDoc's exports of a draw
acdream made (mesh data as CSV, bound buffers as CSV or raw bytes). No printing."""
