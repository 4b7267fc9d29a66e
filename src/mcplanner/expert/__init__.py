"""The SAC expert that OGBench's AntMaze datasets were collected with, trained here on the directional ant."""
