# The published profile (profiles/published): merged over config/config.yaml. Every figure,
# Table II (both tables), the paper comparison and the report are drawn from the committed
# bundle paper_figures/data/ (one training of the full default study, see its manifest.json)
# instead of training: paper_figures/*.png with their source data in paper_figures/source_data/,
# the tables in paper_figures/tables/; logs, the merged summary and the report's tables under
# results/published/.
published: paper_figures/data
results: results/published
