"""Function blocks for programs: Omron PID(190), SCL scaling, zoning and pulse output."""
