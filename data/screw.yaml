# The M8 strength class 8.8 screw of the clamping phase (report sections 8 and 10).
source: "Report, section 8 (M8, class 8.8, E, pitch, free length) and section 10.2 (friction coefficient)"
values:
  youngs_modulus:       {value: 200,  unit: "GPa", symbol: E}
  nominal_diameter:     {value: 8,    unit: "mm",  symbol: d,      note: "M8; the report's k_j = 4 N m/rad implies the nominal (not the stress) area"}
  pitch:                {value: 1.25, unit: "mm",  symbol: p}
  free_length:          {value: 100,  unit: "mm",  symbol: L_0}
  yield_strength:       {value: 640,  unit: "MPa", symbol: sigma_yield}
  fracture_strength:    {value: 800,  unit: "MPa", symbol: sigma_fract}
  thread_radius:        {value: 4,    unit: "mm",  symbol: r_s,    note: "nominal thread radius d/2, eq. (51)"}
  friction_coefficient: {value: 0.1,  unit: "",    symbol: mu,     note: "section 10.2: typical 0.1-0.2, 0.1 assumed"}
