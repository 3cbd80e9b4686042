# The element and reaction table of cellworld (rules.md). Ids are stable; 0 is always vacuum.
# state: none (vacuum only), solid, liquid or gas. Solids are never displaced.
# rules: the rule chain, tried in order: gravity, slide, flow, unbound.
# color: display colour [r, g, b], 0-255.
format: 1
elements:
  - {id: 0, name: vacuum, state: none,   density: 0, rules: [],                      color: [0, 0, 0]}
  - {id: 1, name: stone,  state: solid,  density: 5, rules: [gravity],               color: [128, 128, 128]}
  - {id: 2, name: sand,   state: solid,  density: 4, rules: [gravity, slide],        color: [222, 196, 120]}
  - {id: 3, name: water,  state: liquid, density: 2, rules: [gravity, slide, flow],  color: [40, 110, 230]}
  - {id: 4, name: lava,   state: liquid, density: 3, rules: [gravity, slide, flow],  color: [240, 80, 20]}
  - {id: 5, name: steam,  state: gas,    density: 1, rules: [unbound],               color: [215, 225, 235]}
  # the agents' bodies (docs/agents.md): a solid with no rules, which the automaton never moves
  # nor displaces; only the agents themselves move their cells
  - {id: 6, name: agent,  state: solid,  density: 6, rules: [],                      color: [230, 60, 200]}
reactions:
  # a + b -> c + d: the cell that held a becomes c, the cell that held b becomes d.
  - {reactants: [lava, water], products: [stone, stone]}
  - {reactants: [steam, water], products: [water, water]}
