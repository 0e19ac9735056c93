"""The Python shared by the scripts of scripts/ and the tests: ``cosim``, the fmpy co-simulation
master of HevPlant.fmu and HevController.fmu (run, summary, output files and the command line
that scripts/cosim.py calls); ``fmi_logger``, the process's one FMI logger callback for whatever
drives FMUs through fmpy; ``summaries``, what is computed across the summaries of several runs
(their common fuel density, the SAE J1711 fit); ``docblock``, replacing a generated block of a
Markdown document. A script run as ``python scripts/X.py`` finds the package because Python puts
the script's folder on ``sys.path``; pytest has ``pythonpath = scripts`` (pytest.ini)."""
