"""flightctl: HL-20 lifting-body flight-control testbed on JSBSim.

Subpackages follow the flow of one flight (``docs/architecture.md``), each layer importing only
the layers below it (enforced by ``tests/test_architecture.py``):

  cli          the ``flightctl`` command line
  analysis     metrics, comparison, sweeps, the report, the benchmark
  viz          Rerun recordings and live streaming (reads results, never flies)
  flight       the loop (a schedule of parts), scenarios, events, results, trim
  guidance     TAEM and approach/landing guidance            (pure)
  control      autopilots, the SMC library, allocation       (pure)
  vehicle      the JSBSim edge, aircraft data, DAVE-ML, the point-mass glider
  environment  steady wind, shear, gusts, turbulence settings (pure)
  core         state records and frames, runway, atmosphere, packaged resources (pure)
"""

__version__ = "0.11.0"
