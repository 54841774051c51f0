from burrowlab.sim.granular import Bed, BurrowSim, SimParams, SimReading, simulate

__all__ = ["Bed", "BurrowSim", "SimParams", "SimReading", "simulate"]
