"""The time-domain simulation: records, plant, sites, TDPC, ports, channel, loop, batch."""
