"""The run folder's files: their schemas, writers and readers, in one package. Recorders
write through it; render, report and the viewer read through it; it imports nothing of
the simulation."""
