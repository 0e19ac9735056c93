#!/usr/bin/env python3
"""Coupled co-simulation of HevPlant.fmu and HevController.fmu (FMI 2.0 Co-Simulation, fmpy):
the command line of the master in hevtools/cosim.py, whose docstring describes the coupling, the
output files and the options (``scripts/cosim.py --help``)."""
import sys

from hevtools import cosim

if __name__ == "__main__":
    sys.exit(cosim.main())
