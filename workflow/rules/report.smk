# The HTML report (snakemake --report report.html).  Its front page is
# workflow/report/workflow.rst: it takes in the sections that the summary and gallery rules
# write next to the results (chitah.steps.report).  These functions label the candidate
# figures in the report's table (rank by chi^2, id, chi^2, theta_E, truth) and sort them
# into one subcategory per release and kind; Snakemake calls them when it writes the report.


def report_figure_labels(wildcards, output):
    from chitah.steps.report import figure_labels

    return figure_labels(output.index, wildcards.id)


def report_figure_subcategory(wildcards, output):
    from chitah.steps.report import figure_subcategory

    return figure_subcategory(output.index, wildcards.id, wildcards.release)
