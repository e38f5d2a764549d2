"""Maxon motor and gearhead catalog: typed records, loading, queries and consistency checks.

The shipped catalog (``catalogs/``, see its README) joins two sources:

* the Motor-Gearbox Database (MGDB) tables ``mgdb_maxon_motors.csv`` (640 motors),
  ``mgdb_maxon_gearboxes.csv`` (1897 gearheads, one row per ratio) and
  ``mgdb_maxon_compat.csv`` (which gearheads mount on which motor);
* the curated ``maxon_catalog.yaml`` (34 motors, 303 gearhead ratios with full datasheet fields and a
  provenance mark per field) and ``curated_compat.yaml`` (compatibility of curated motors that have
  no MGDB row).

A curated record and an MGDB row with the same order number are one product: they are merged into
one record (curated value first, MGDB value where the curated one is missing) that answers to the
curated key, the MGDB key and the order number, e.g. ``catalog.motor("310007")``,
``catalog.motor("RE30_60W_24V_310007")``, ``catalog.gearhead("166940")``,
``catalog.gearhead("MM_166940")``.

Every physical quantity is SI: V, A, ohm, H, N m, N m/A, V s/rad, rad/s, kg, kg m^2, K/W, s;
temperatures in degrees Celsius. Unknown values are ``nan``, "no limit" is ``inf``. Each record keeps
``provenance`` (field -> where the value came from: ``source:<ID>``, ``MGDB``, ``derived: ...``,
``recalled``) and ``locations`` (origin -> ``file:line``).

User mistakes (a missing file or column, a value that is not a number, a negative or zero value where
a positive one is required, a duplicate key, an unknown key) raise
:class:`biped_ocp.errors.CatalogError` with one paragraph naming the file, line and column.

The package, bottom to top: :mod:`.records` (the record types), :mod:`.parsers` (cells and MGDB
CSVs), :mod:`.curated` (the curated YAML form), :mod:`.queries` (:class:`Catalog`), :mod:`.checks`
(datasheet consistency) and :mod:`.loading` (files -> :class:`Catalog`); :mod:`.drivers` holds the
motor-driver table. Every public name of the
former ``biped_ocp.catalog`` module is re-exported here.
"""

from biped_ocp.catalog.checks import (
    GEARHEAD_RULES,
    IRON_CORE_FAMILIES,
    KN_KT_PRODUCT,
    MOTOR_RULES,
    Finding,
    Rule,
    check_catalog,
    format_findings,
)
from biped_ocp.catalog.curated import (
    YAML_COMPAT_KEYS,
    YAML_GEARHEAD_KEYS,
    YAML_GEARHEAD_OTHER_KEYS,
    YAML_MOTOR_OTHER_KEYS,
    YAML_TOP_KEYS,
)
from biped_ocp.catalog.drivers import (
    DriverLimits,
    DriverRecord,
    find_driver,
    load_drivers,
    resolve_driver,
)
from biped_ocp.catalog.loading import (
    load_catalog,
    load_catalog_files,
    load_catalog_path,
)
from biped_ocp.catalog.parsers import (
    MGDB_GEARHEAD_COLUMNS,
    MGDB_MOTOR_COLUMNS,
    MGDB_MOTOR_IGNORED,
    YAML_MOTOR_KEYS,
    Requirement,
)
from biped_ocp.catalog.queries import (
    Catalog,
)
from biped_ocp.catalog.records import (
    CATALOG_FILES,
    CURATED_COMPAT_FILE,
    CURATED_FILE,
    FIELD_UNITS,
    GEARHEAD_FLOAT_FIELDS,
    MGDB_COMPAT_FILE,
    MGDB_GEARHEADS_FILE,
    MGDB_MOTORS_FILE,
    MOTOR_FLOAT_FIELDS,
    NAN,
    RPM,
    Gearhead,
    Motor,
    gearhead_as_dict,
    motor_as_dict,
    with_values,
)

__all__ = [
    "DriverLimits",
    "DriverRecord",
    "find_driver",
    "load_drivers",
    "resolve_driver",
    "CATALOG_FILES",
    "CURATED_COMPAT_FILE",
    "CURATED_FILE",
    "FIELD_UNITS",
    "Catalog",
    "Finding",
    "GEARHEAD_FLOAT_FIELDS",
    "GEARHEAD_RULES",
    "Gearhead",
    "IRON_CORE_FAMILIES",
    "KN_KT_PRODUCT",
    "MGDB_COMPAT_FILE",
    "MGDB_GEARHEADS_FILE",
    "MGDB_GEARHEAD_COLUMNS",
    "MGDB_MOTORS_FILE",
    "MGDB_MOTOR_COLUMNS",
    "MGDB_MOTOR_IGNORED",
    "MOTOR_FLOAT_FIELDS",
    "MOTOR_RULES",
    "Motor",
    "NAN",
    "RPM",
    "Requirement",
    "Rule",
    "YAML_COMPAT_KEYS",
    "YAML_GEARHEAD_KEYS",
    "YAML_GEARHEAD_OTHER_KEYS",
    "YAML_MOTOR_KEYS",
    "YAML_MOTOR_OTHER_KEYS",
    "YAML_TOP_KEYS",
    "check_catalog",
    "format_findings",
    "gearhead_as_dict",
    "load_catalog",
    "load_catalog_files",
    "load_catalog_path",
    "motor_as_dict",
    "with_values",
]
