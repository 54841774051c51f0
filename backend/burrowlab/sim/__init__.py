from burrowlab.sim.granular import Bed, BurrowSim, SimParams, SimReading

__all__ = ["Bed", "BurrowSim", "SimParams", "SimReading"]
