# Generated floor families (docs/floors.md#generated-floor-families): each family draws a floor
# in the floor-file format from a seed alone (raddqn.world.families; `raddqn floors generate
# --family NAME --seed K`). Every key below is described in docs/floors.md; the file is read
# with yaml.safe_load and checked, one line per problem.
#
# The move cap of every family is moves_per_side x the longer side of its grid: 30 on the
# paper's 10 x 10 (Table I's limit).
moves_per_side: 3

families:
  paper-10:
    title: like the paper's floors (section III)
    size: [10, 10]
    sources: {count: [2, 3], strengths: [2.5, 5, 7.5, 10], clearance: 2}
    walls: {model: none}
    placement: paper-corners
    splits: {train: [0, 1000], test: [1000, 1100]}

  rooms-16:
    title: rooms and doors
    size: [16, 16]
    sources: {count: [2, 4], strengths: [2.5, 5, 7.5, 10], clearance: 2}
    walls: {model: rooms, min_room: 3, max_room: 6, door: 1}
    shielding: {transmission: 0.1}
    placement: opposite-corners
    splits: {train: [0, 1000], test: [1000, 1100]}

  maze-24:
    title: a maze of corridors with loops
    size: [24, 24]
    sources: {count: [3, 5], strengths: [2.5, 5, 7.5, 10], clearance: 2}
    walls: {model: maze, corridor: 2, open_percent: 10}
    shielding: {transmission: 0.1}
    placement: opposite-corners
    splits: {train: [0, 1000], test: [1000, 1100]}

  hall-40:
    title: a large hall with pillars
    size: [40, 40]
    sources: {count: [4, 8], strengths: [2.5, 5, 7.5, 10], clearance: 2}
    walls: {model: pillars, pillar: 2, pitch: 5, margin: 3, percent: 60}
    shielding: {transmission: 0.1}
    placement: opposite-sides
    splits: {train: [0, 1000], test: [1000, 1100]}
