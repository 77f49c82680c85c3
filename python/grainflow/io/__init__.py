"""File formats of grainflow: H5MD run files, VTK/ParaView series and LAMMPS text files."""

from .h5md import H5MDWriter, read_h5md, summarize
from .lammps import DumpFrame, LammpsData, read_data, read_dump, write_data, write_dump
from .vtk import VTKSeriesWriter, read_pvd, read_vtu

__all__ = [
    "DumpFrame",
    "H5MDWriter",
    "LammpsData",
    "VTKSeriesWriter",
    "read_data",
    "read_dump",
    "read_h5md",
    "read_pvd",
    "read_vtu",
    "summarize",
    "write_data",
    "write_dump",
]
