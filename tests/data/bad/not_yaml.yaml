just: [unclosed
  - x: y
