# yaml-language-server: $schema=../editors/vscode/scmg.schema.json
# The YAML form of specs/paper-warehouse.scmg: the same AST, one key per construct. Expressions
# and properties are strings in the DSL's syntax; errors point at their line and column here.
scmg: paper_warehouse_yaml
targets: [csg, mdp, smg]

layout:
  name: tiny
  grid: |
    ..........
    .xx....xx.
    .xx....xx.
    .xx....xx.
    .xx....xx.
    .xx....xx.
    .xx....xx.
    .xx....xx.
    .xx....xx.
    ..........
    ....gg....

kinematics: absolute
robots:
  - {name: r1, at: [0, 0]}
  - {name: r2, at: [9, 0]}
players:
  player1: [r1]
  player2: [r2]

shelves: 2
requests: {size: 2, replacement: uniform}

costs:
  - {name: collision, limit: 0}
rewards:
  - {name: delivery, param: r, condition: "delivered(r)", value: 1, scope: individual}
discount: 0.99

labels:
  reach_target: "any r: at(r, goal) and carrying(r)"
  safe: "!collision"

properties:
  - {name: P1, tag: functional, formula: '<<player1, player2>> Pmax=? [F reach_target]', expect: 1.0}
  - {name: P2, tag: functional, formula: '<<player1, player2>> R{"collision"}min=? [C]', expect: 0.0}
  - {name: P3, tag: functional, formula: '<<player1, player2>> Pmin=? [F safe]', expect: 1.0}
  - {name: S1, tag: safety, formula: '<<player1, player2>> Pmax=? [F collision]', expect: 0.0}

model: {keep: [position, load], drop: [requests]}
train:
  scpo: {steps: 2.0e+6, seeds: [0, 1, 2], cost_limit: {collision: 0}}
