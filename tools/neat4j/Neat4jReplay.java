import evolutionaryrobotics.evolution.neat.core.NEATChromosome;
import evolutionaryrobotics.evolution.neat.core.NEATGADescriptor;
import evolutionaryrobotics.evolution.neat.core.NEATGene;
import evolutionaryrobotics.evolution.neat.core.NEATGeneticAlgorithm;
import evolutionaryrobotics.evolution.neat.core.NEATLinkGene;
import evolutionaryrobotics.evolution.neat.core.NEATNodeGene;
import evolutionaryrobotics.evolution.neat.core.NEATSpecieManager;
import evolutionaryrobotics.evolution.neat.core.mutators.NEATMutator;
import evolutionaryrobotics.evolution.neat.core.pselectors.TournamentSelector;
import evolutionaryrobotics.evolution.neat.core.xover.NEATCrossover;
import evolutionaryrobotics.evolution.neat.ga.core.Chromosome;
import evolutionaryrobotics.evolution.neat.ga.core.FitnessFunction;
import evolutionaryrobotics.evolution.neat.ga.core.Gene;

import java.io.OutputStream;
import java.io.PrintStream;
import java.util.HashSet;
import java.util.Properties;
import java.util.Random;

/**
 * Runs the seed's own NEAT4J classes for tools/neat4j_replay.py (thymio_adapt's harness; it
 * is compiled against the original sources and copies none of them).
 *
 * "ga": the GA of one robot (NEATGeneticAlgorithm with NEATMutator, NEATCrossover and
 * TournamentSelector, set up as NEATEvolution.configureDescriptor does) under a neutral,
 * random fitness; per generation and run one line: run, generation, population, link genes,
 * enabled link genes, hidden node genes (means per genome), species among the evaluated
 * genomes, threshold. A run that throws prints "# run R failed at G: ...".
 *
 * "compat": NEATSpecieManager.compatibilityScore on random chromosomes (sorted or not); one
 * line per case: coefficients, then each chromosome as innovation numbers and weights (NaN
 * marks a node gene), then the score.
 */
public class Neat4jReplay {
    public static void main(String[] args) throws Exception {
        Properties p = new Properties();
        for (int i = 1; i < args.length; i++) {
            int eq = args[i].indexOf('=');
            p.setProperty(args[i].substring(0, eq), args[i].substring(eq + 1));
        }
        PrintStream out = System.out;
        // the GA prints every fitness it sees; keep the harness's lines apart
        System.setOut(new PrintStream(new OutputStream() { public void write(int b) {} }));
        if (args[0].equals("ga")) {
            ga(p, out);
        } else {
            compat(p, out);
        }
        out.flush();
    }

    static void ga(Properties p, PrintStream out) {
        int runs = Integer.parseInt(p.getProperty("runs"));
        int generations = Integer.parseInt(p.getProperty("generations"));
        long seed = Long.parseLong(p.getProperty("seed", "1"));
        for (int run = 0; run < runs; run++) {
            final Random fit = new Random(seed * 1000003L + run);
            NEATGADescriptor d = descriptor(p);
            NEATGeneticAlgorithm ga = new NEATGeneticAlgorithm(d);
            ga.pluginFitnessFunction(new FitnessFunction() {
                public double evaluate(Chromosome c) { return fit.nextDouble(); }
                public int requiredChromosomeSize() { return 0; }
                public void setProbability(double x) {}
            });
            ga.pluginCrossOver(new NEATCrossover());
            ga.pluginMutator(new NEATMutator());
            ga.pluginParentSelector(new TournamentSelector());
            ga.createPopulation();
            int g = 0;
            try {
                for (g = 0; g < generations; g++) {
                    ga.runEpoch();
                    Chromosome[] pop = ga.givePopulation();
                    double links = 0, enabled = 0, hidden = 0;
                    HashSet<Integer> species = new HashSet<>();
                    for (Chromosome c : pop) {
                        species.add(((NEATChromosome) c).getSpecieId());
                        for (Gene gene : c.genes()) {
                            if (gene instanceof NEATLinkGene) {
                                links++;
                                if (((NEATLinkGene) gene).isEnabled()) enabled++;
                            } else if (gene instanceof NEATNodeGene
                                    && ((NEATNodeGene) gene).getType() == NEATNodeGene.HIDDEN) {
                                hidden++;
                            }
                        }
                    }
                    out.println(run + " " + g + " " + pop.length + " " + links / pop.length + " "
                            + enabled / pop.length + " " + hidden / pop.length + " "
                            + species.size() + " " + d.getThreshold());
                    ga.runEvolutionCycle(pop);
                }
            } catch (RuntimeException e) {
                out.println("# run " + run + " failed at " + g + ": " + e);
            }
        }
    }

    static void compat(Properties p, PrintStream out) {
        Random r = new Random(Long.parseLong(p.getProperty("seed", "1")));
        int cases = Integer.parseInt(p.getProperty("cases"));
        for (int k = 0; k < cases; k++) {
            int pins = 1 + r.nextInt(6);
            Gene[] a = chromosome(r, pins);
            Gene[] b = r.nextInt(4) == 0 ? a.clone() : chromosome(r, pins);
            if (r.nextBoolean()) shuffleTail(r, b, pins);
            double ce = r.nextInt(4) * 0.5, cd = r.nextInt(4) * 0.5, cw = r.nextDouble();
            double score = NEATSpecieManager.compatibilityScore(
                    new NEATChromosome(a), new NEATChromosome(b), ce, cd, cw);
            StringBuilder s = new StringBuilder();
            s.append(ce).append(' ').append(cd).append(' ').append(cw);
            for (Gene[] c : new Gene[][] {a, b}) {
                s.append(" | ").append(c.length);
                for (Gene g : c) s.append(' ').append(((NEATGene) g).getInnovationNumber());
                for (Gene g : c) {
                    s.append(' ').append(g instanceof NEATLinkGene
                            ? Double.toString(((NEATLinkGene) g).getWeight()) : "NaN");
                }
            }
            s.append(" | ").append(score);
            out.println(s);
        }
    }

    /** Pins 1..pins (node genes), then links and nodes with distinct numbers, sorted or not. */
    static Gene[] chromosome(Random r, int pins) {
        int n = pins + r.nextInt(30);
        Gene[] genes = new Gene[n];
        HashSet<Integer> used = new HashSet<>();
        int next = pins;
        for (int i = 0; i < n; i++) {
            int number;
            if (i < pins) {
                number = i + 1;
            } else {
                do { next += 1 + r.nextInt(3); number = next; } while (used.contains(number));
            }
            used.add(number);
            if (i < pins || r.nextInt(5) == 0) {
                genes[i] = new NEATNodeGene(number, number, 0.5, NEATNodeGene.HIDDEN, 0.0);
            } else {
                genes[i] = new NEATLinkGene(number, true, 0, 0, Math.round(r.nextGaussian() * 8) / 8.0);
            }
        }
        if (r.nextBoolean()) shuffleTail(r, genes, pins);
        return genes;
    }

    static void shuffleTail(Random r, Gene[] genes, int pins) {
        for (int i = genes.length - 1; i > pins; i--) {
            if (r.nextInt(3) == 0) {
                int j = pins + r.nextInt(i - pins + 1);
                Gene t = genes[i]; genes[i] = genes[j]; genes[j] = t;
            }
        }
    }

    static double num(Properties p, String k) { return Double.parseDouble(p.getProperty(k)); }

    /** NEATEvolution.configureDescriptor's settings for one design row (NEATEvolution.java:390-490). */
    static NEATGADescriptor descriptor(Properties p) {
        NEATGADescriptor d = new NEATGADescriptor();
        int maxAge = (int) num(p, "max_species_age");
        d.setPopulationSize((int) num(p, "population_size"));
        d.setPXover(num(p, "p_xover"));
        d.setPMutation(num(p, "p_mutation"));
        d.setPWeightReplaced(num(p, "p_weight_replaced"));
        d.setPToggleLink(0.0);
        d.setMaxPerturb(num(p, "max_perturb"));
        d.setPMutateBias(num(p, "p_mutation"));
        d.setMaxBiasPerturb(num(p, "max_perturb"));
        d.setPAddLink(num(p, "p_add_link"));
        d.setPAddNode(num(p, "p_add_node"));
        d.setSpecieCount((int) num(p, "species_count"));
        d.setMaxSpecieAge(maxAge);
        d.setExcessCoeff(num(p, "excess_coeff"));
        d.setDisjointCoeff(num(p, "disjoint_coeff"));
        d.setWeightCoeff(num(p, "weight_coeff"));
        d.setThreshold(num(p, "threshold"));
        d.setCompatabilityChange(num(p, "threshold_change"));
        d.setSpecieAgeThreshold((int) Math.round(maxAge * num(p, "species_age_threshold")));
        d.setSpecieYouthThreshold((int) Math.round(maxAge * num(p, "species_youth_threshold")));
        d.setAgePenalty(num(p, "age_penalty"));
        d.setYouthBoost(num(p, "youth_boost"));
        d.setSurvivalThreshold(num(p, "survival_threshold"));
        d.setKeepBestEver(Boolean.parseBoolean(p.getProperty("keep_best_ever")));
        d.setCopyBest(Boolean.parseBoolean(p.getProperty("copy_best")));
        d.setFeatureSelection(false);
        d.setExtraFeatureCount(0);
        d.setEleEvents(false);
        d.setRecurrencyAllowed(true);
        d.setNaturalOrder(false);
        d.setInputNodes(Integer.parseInt(p.getProperty("inputs")));
        d.setOutputNodes(Integer.parseInt(p.getProperty("outputs")));
        return d;
    }
}
