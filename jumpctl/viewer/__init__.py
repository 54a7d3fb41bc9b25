"""The meshcat viewer of result directories (reads files only)."""

from jumpctl.viewer.meshcat_viewer import MODEL_URDFS, JumpViewer, ViewerError, start_server

__all__ = ["JumpViewer", "ViewerError", "start_server", "MODEL_URDFS"]
