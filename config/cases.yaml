# Scenario catalogue of the RadDQN study.
#
# Frame: the paper's. x grows to the right, y grows upwards, cells (x, y) with 0 <= x, y < N.
# S = start (entry), E = exit. The authors' release indexes cells (row, col) = (y, x).
#
# Each case: title, sources [{name, pos: [x, y], strength}], provenance; optional grid_size,
# start, exit (otherwise from `defaults`) and screened (true: the layout was chosen by a
# training screen for agreeing with the paper, so agreement there is not independent
# evidence). Strength is S_i in eq. 2 (Gamma * S_i / R^2).
defaults:
  grid_size: 10
  start: [0, 9]
  exit: [9, 0]

cases:
  case1:
    title: "Case I: two equal sources off the S-E diagonal"
    sources:
      - {name: S1, pos: [2, 2], strength: 5}
      - {name: S2, pos: [7, 7], strength: 5}
    provenance: >-
      Positions (2, 2) and (7, 7) are stated in the paper (section III-A and the seed-sensitivity
      paragraph). The paper calls the strengths equal but does not state them; 5 is the only
      equal strength the paper states anywhere (Case V1), so both are 5.

  case2:
    title: "Case II: two equal sources on the S-E diagonal's side"
    sources:
      - {name: S1, pos: [2, 2], strength: 5}
      - {name: S2, pos: [4, 4], strength: 5}
    provenance: >-
      Positions (2, 2) and (4, 4) are stated in the paper (section III-A). Equal strengths are
      not stated; 5 as for case1.

  case3:
    title: "Case III: a stronger source close to S"
    sources:
      - {name: S1, pos: [0, 7], strength: 7.5}
      - {name: S2, pos: [1, 0], strength: 5}
      - {name: S3, pos: [0, 4], strength: 5}
    screened: true
    provenance: >-
      Reconstructed, and chosen by training: positions are only in the paper's missing Fig. 4a.
      The text (section III-B-1) says one source of relatively higher strength sits close to S,
      so that the first moves are heavily penalised, and that the agent must find the
      low-exposure zone far from the entrance. S1 (7.5, one and a half times the others) stands
      two cells below S = (0, 9); two ordinary sources (5) sit on the left wall at (0, 4) and
      by the bottom-left corner at (1, 0), so the low-exposure zone is the right half (the mean
      exposure within two cells of S is about 15 times that within two cells of E). Among the
      layouts of this kind screened with raddqn.world.ground_truth and one training run each (seed
      3007; see the README), this one came closest to Table II's Case III (vanilla -0.54,
      restricted 0.18 against the paper's -0.48, 0.13); the 30-run grid then confirmed it.
      Checked with raddqn.world.ground_truth: the Dijkstra path steps first to (1, 9), the neighbour
      of S farthest from S1, then gets steadily farther from S1 along the top wall and down
      the diagonal to the right wall (12 moves).

  case4:
    title: "Case IV: high exposure near E, low near S"
    sources:
      - {name: S1, pos: [4, 1], strength: 5}
      - {name: S2, pos: [6, 2], strength: 5}
      - {name: S3, pos: [7, 0], strength: 5}
    screened: true
    provenance: >-
      Reconstructed, and chosen by training: positions are only in the paper's missing Fig. 4b.
      The text (section III-B-1) says the area near E has high exposure and the area near S low
      exposure, that the agent must take crucial diversions to follow the Dijkstra path, that
      partially restricted exploration converges quickly and that restricted exploration does
      not converge (Table II: DNC), its agent stuck in the zone it has explored. Three ordinary
      sources (5) sit in the bottom-right quadrant round E (the mean exposure over the free
      cells within two cells of E is about 18 times that near S). Among the layouts of this
      kind screened with raddqn.world.ground_truth and one training run each (seed 3007; see the
      README), this one reproduced Table II's pattern: vanilla about -0.4, partial converging,
      restricted not converging; the 30-run grid then confirmed it. Checked with
      raddqn.world.ground_truth: the Dijkstra path runs along the top wall, turns down the
      diagonal at (5, 9) and down the right wall at (9, 5) (two changes of heading), away from
      the straight S-E diagonal; the exact optimum of the agent's discounted objective exits
      (13 moves), so lingering near S is a failure to learn, not a better policy.

  case5:
    title: "Case V: two optimal paths of equal exposure and length"
    sources:
      - {name: S1, pos: [4, 5], strength: 5}
      - {name: S2, pos: [1, 1], strength: 5}
      - {name: S3, pos: [8, 8], strength: 5}
    provenance: >-
      Reconstructed: positions are only in the paper's missing Fig. 4c. The text (section
      III-B-1) says two paths A and B give the same minimum exposure with the same number of
      steps, and that Dijkstra returns only one of them. The layout is symmetric under the
      reflection (x, y) -> (9 - y, 9 - x) about the S-E diagonal x + y = 9, which fixes S and E:
      S1 lies on that diagonal and blocks it, S2 and S3 are each other's mirror image, so every
      optimal path has a mirrored twin of equal exposure and length. Checked with
      raddqn.world.ground_truth: exactly two minimum-exposure paths, 12 moves each, one down the left
      wall and along the bottom, its mirror along the top wall and down the right.

  v1:
    title: "Case V1: three sources of equal strength"
    sources:
      - {name: S1, pos: [0, 6], strength: 5}
      - {name: S2, pos: [9, 6], strength: 5}
      - {name: S3, pos: [6, 0], strength: 5}
    provenance: >-
      Positions are the release's three-source layout (release cells (6, 0), (6, 9), (0, 6) as
      (row, col)) in the paper frame; strengths 5/5/5 as stated in the paper (section III-B-2)
      and the release's scenario folder 555.

  v2:
    title: "Case V2: S1 twenty-fold stronger"
    sources:
      - {name: S1, pos: [0, 6], strength: 100}
      - {name: S2, pos: [9, 6], strength: 5}
      - {name: S3, pos: [6, 0], strength: 5}
    provenance: >-
      As v1 with S1 raised twenty-fold (paper section III-B-2): 100/5/5.

  v3:
    title: "Case V3: S1 and S2 twenty-fold stronger"
    sources:
      - {name: S1, pos: [0, 6], strength: 100}
      - {name: S2, pos: [9, 6], strength: 100}
      - {name: S3, pos: [6, 0], strength: 5}
    provenance: >-
      As v1 with S1 and S2 raised twenty-fold (paper section III-B-2) and the release's scenario
      folder 100_100_5: 100/100/5.

  release:
    title: "The authors' release default configuration"
    sources:
      - {name: S1, pos: [0, 6], strength: 25}
      - {name: S2, pos: [9, 6], strength: 25}
      - {name: S3, pos: [6, 0], strength: 5}
    provenance: >-
      The release's own default (release cells (6, 0), (6, 9), (0, 6) with strengths 25, 25, 5)
      in the paper frame. Not a paper case: used to compare with the release and to benchmark.
