/* murkit report: draws the Plotly figures listed in the JSON block #murkit-data (key "figures"). */
(function () {
  "use strict";
  const dataNode = document.getElementById("murkit-data");
  if (!dataNode || typeof Plotly === "undefined") {
    return;
  }
  const figures = JSON.parse(dataNode.textContent).figures || [];
  const config = { displaylogo: false, responsive: true };
  for (const fig of figures) {
    const div = document.getElementById(fig.id);
    if (div) {
      Plotly.newPlot(div, fig.figure.data, fig.figure.layout, config);
    }
  }
})();
