# Software environment of the optional high-fidelity reference (rule hifi_case, `snakemake hifi`) for
# `snakemake --sdm conda`: the environment of every rule (flexstudy.yaml) plus the Exudyn engine.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - numpy==2.4.6
      - scipy==1.17.1
      - pandas==3.1.2
      - pyarrow==26.0.1
      - tabulate==0.10.0
      - matplotlib==3.11.2
      - PyYAML==6.0.4
      - jsonschema==4.26.0
      - sympy==1.14.0
      - numba==0.68.1
      - llvmlite==0.50.0
      - pyDOE3==1.6.2
      - SALib==1.6.0
      - multiprocess==0.70.19
      - dill==0.4.1
      - exudyn==1.13.6
