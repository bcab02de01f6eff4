"""The flight recorder (issue 29): every published controller state, written to MCAP.

- `codec`: a `ControllerState` as JSON and back, exactly;
- `channels`: the recording's channels (the state, the joints as `foxglove.JointStates`,
  stops and faults as `foxglove.Log`) and each state's messages;
- `files`: the recordings folder, files rotated by size and age within a total size;
- `process`: the recorder process, reading the controller's ring of states in turn;
- `read`: reading recordings back (a killed recorder's file up to its last chunk), what a
  file holds, a window cut into a new file.
"""
