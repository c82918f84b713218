"""The quanser_rip machine."""
