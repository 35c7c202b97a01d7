"""excavator-gym: a JAX model of a hydraulic excavator front with a closed energy ledger."""

__version__ = "0.1.0"
