"""The arm, the tank and its contents as shapes and colours, for every 3-D view.

- `meshes`: trimesh bodies of the arm's links and joints, the tank's wall, floor, dome and
  riser, the contents' objects and the waste's surface (feet, the tank frame);
- `palette`: the station's colours (links, tank, warnings, ramps).

The station's viser scene (`app.ui`), the replay's and the recording's Foxglove scene
(`app.recorder.scene`) draw from these, so that all three show the same arm and tank.
"""
