"""ROKAD knee assist device: CAN protocol, safe driver, simulated device (seed ch. 6.6-6.7)."""
