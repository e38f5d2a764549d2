description: >-
  Gearhead compatibility of the curated motors in maxon_catalog.yaml that have no row in the MGDB
  compatibility table (mgdb_maxon_compat.csv). Curated motors that do have an MGDB row (same order
  number) take their compatibility from MGDB and are not listed here. Each entry names the gearhead
  families (as in maxon_catalog.yaml), explicit gearheads (order numbers or keys) and/or an MGDB motor
  whose compatibility it copies (`like`), and says where the statement comes from. Motors that are
  not listed have no known compatible gearhead: they can be looked up but never screened with one.
compatibility:
  RE30_60W_24V_310007:
    families: [GP 32 A, GP 32 C]
    source: >-
      paper (Radkhah and von Stryk, IROS 2011, Sec. IV-B: RE 30 310007 with GP 32 C 166940);
      CN268214 (module RE_268214, the same winding, shipped with GP_166167 = GP 32 A and
      GP_166936 = GP 32 C). GP 32 HP not confirmed for RE 30 by a found source: left out.
  RE30_60W_48V_310009:
    families: [GP 32 A, GP 32 C]
    source: >-
      derived: 48 V winding of the same RE 30 housing and flange as 310007 (PR2, PEZENT), so the
      same gearhead families.
  RE25_20W_24V_118752:
    families: [GP 26 B (special programme)]
    source: >-
      TENDON (RE 25 118752 used with GP 26 B 144039); CN268214 (RE_118752 and GP_144043 in the
      same module).
  EC4pole30_200W_36V_305014:
    like: MM_305013
    gearheads: ['326666']
    source: >-
      SEA305014 (EC-4pole 30 305014 with GP 32 HP 326666); like the 24 V and 48 V windings of the
      same housing (MGDB MM_305013, MM_305015).
  ECi40_48V_488607:
    like: MM_496660
    source: >-
      inferred: rotor inertia 44 g cm^2 and 390 g match the EC-i 40 rows 496660/496661 of MGDB
      (maxon_catalog.md), whose compatibility (GP 42 C) is copied. Not confirmed by a datasheet.
