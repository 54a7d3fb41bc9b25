"""Result files, the contract between computing and looking: atomic writes and the schema."""

from jumpctl.io.results import load_result, write_result

__all__ = ["load_result", "write_result"]
