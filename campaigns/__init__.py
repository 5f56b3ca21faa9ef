"""The shipped dispersion campaigns, packaged with flightctl as ``flightctl.campaigns`` (data only)."""
