"""Robot descriptions bundled with ctkit (installed as ``ctkit.robots_data``)."""
