"""Input and output: results (HDF5), saved and cached packings, ParaView output."""

from .results import output_folder, read_results, write_results

__all__ = ["output_folder", "read_results", "write_results"]
