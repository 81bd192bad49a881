# A 12 x 10 floor with a wall between two sources and shielding (docs/floors.md).
title: Two sources behind a wall with a door
provenance: hand-made example for docs/floors.md
size: [12, 10]
start: [0, 9]
exit: [11, 0]
sources:
  - {name: A, pos: [3, 3], strength: 2.0}
  - {name: B, pos: [9, 6], strength: 1.0}
walls: [[6, 0], [6, 1], [6, 2], [6, 3], [6, 4], [6, 5], [6, 6], [6, 8], [6, 9]]
shielding: {transmission: 0.1}
max_moves: 40
