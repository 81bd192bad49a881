# The published profile: redraw every figure and table from the committed bundle, no training,
#   snakemake --cores 2 --profile profiles/published all
#   snakemake --cores 2 --profile profiles/published paper_figures/fig3_two_sources.png
#   snakemake --profile profiles/published --report results/published/report.html
configfile: config/published.yaml
rerun-incomplete: true
