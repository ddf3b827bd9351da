# Site overrides of the report and inspect commands (not a Hydra app: key=value arguments are
# merged on top of the section of the command). The defaults and their meaning are the schemas'
# in sasgen/report/config.py (ReportConfig, SurrogateTableConfig) and sasgen/inspect/config.py
# (ReplayConfig, ExploreConfig); set a key in a
# section below to change it for every invocation, e.g. `report: {heatmap_run: best}`.
#   python -m sasgen.report experiment=<name> [tracking_uri=...] [out=reports/<name>]
#   python -m sasgen.report.surrogate_table experiment=<name>
#   python -m sasgen.inspect.replay run_id=<id> [best | cell=i,j | measures=m1,m2]
#   python -m sasgen.inspect.explore run_id=<id> [top=K]
# the paper's domain order (Tables 2-3); domains of your own follow alphabetically
report: {domain_order: [teleop, teleop_blend, collab1, collab2, collab1_human]}
surrogate_table: {domain_order: [teleop, teleop_blend, collab1, collab2, collab1_human]}
replay: {}
explore: {}
