"""What a run is judged by: metrics, comfort, reports and the independent references of the equations."""
