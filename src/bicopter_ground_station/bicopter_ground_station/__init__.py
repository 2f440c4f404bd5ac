"""Ground station: live web page of the graph and a Foxglove WebSocket endpoint."""
