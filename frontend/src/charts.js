import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";

const COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"];

export function lineChart(target, { title, xLabel, yLabel, series, width = 720, height = 300 }) {
  const options = {
    title,
    width,
    height,
    scales: { x: { time: false } },
    axes: [{ label: xLabel }, { label: yLabel }],
    series: [
      {},
      ...series.map((s, i) => ({
        label: s.label,
        stroke: s.colour || COLOURS[i % COLOURS.length],
        dash: s.dash,
        fill: s.fill,
        width: 1.5,
      })),
    ],
  };
  const data = [[], ...series.map(() => [])];
  return new uPlot(options, data, target);
}

export { COLOURS };
