"""The interactive 3D viewer of plans (`handover view`), on viser: a browser client served by this process."""
