"""The operator's 3-D station UI in viser: scene, GUI, one operator at a time."""
